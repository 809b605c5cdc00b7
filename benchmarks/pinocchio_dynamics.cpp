// Pinocchio's C++ crba + nonLinearEffects on a URDF, timed in C++ (no Python in the timing).
//
// Built and run by benchmarks/bench_hand.py against the headers and libraries of the installed `pin` wheel
// (site-packages/cmeel.prefix), Eigen from `cmeel-eigen`:
//
//     pinocchio_dynamics URDF GX GY GZ EVALUATIONS REPEATS < states
//
// The model is built with pinocchio::urdf::buildModel(URDF, model) (mimic = false: every revolute joint is a
// free coordinate, so a 4-joint finger has nq = nv = 4), model.gravity.linear = (GX, GY, GZ). `states` holds
// K lines of 2 nq numbers, q then v. The program prints, for each state, "state k", the full M (its strict
// lower triangle copied from the upper one, which is all crba computes) and b = nonLinearEffects, every number
// with 17 significant digits, so the caller can check them. Then it times EVALUATIONS evaluations of
// crba(model, data, q) + nonLinearEffects(model, data, q, v), cycling through the K states, after a warm-up
// of EVALUATIONS / 10, REPEATS times with std::chrono::steady_clock, and prints "ns_per_evaluation t" per
// repeat. A checksum of M(0, 0) and b(0) is printed so that the loop cannot be optimised away.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/parsers/urdf.hpp"

int main(int argc, char ** argv)
{
  if (argc != 7)
  {
    std::fprintf(stderr, "usage: %s URDF GX GY GZ EVALUATIONS REPEATS < states\n", argv[0]);
    return 2;
  }
  pinocchio::Model model;
  pinocchio::urdf::buildModel(std::string(argv[1]), model);
  model.gravity.linear(Eigen::Vector3d(std::atof(argv[2]), std::atof(argv[3]), std::atof(argv[4])));
  const long evaluations = std::atol(argv[5]);
  const int repeats = std::atoi(argv[6]);
  pinocchio::Data data(model);
  const int nq = model.nq, nv = model.nv;
  std::printf("nq %d nv %d\n", nq, nv);

  std::vector<Eigen::VectorXd> qs, vs;
  for (;;)
  {
    Eigen::VectorXd q(nq), v(nv);
    bool ok = true;
    for (int i = 0; i < nq && ok; ++i)
      ok = static_cast<bool>(std::cin >> q[i]);
    for (int i = 0; i < nv && ok; ++i)
      ok = static_cast<bool>(std::cin >> v[i]);
    if (!ok)
      break;
    qs.push_back(q);
    vs.push_back(v);
  }
  const std::size_t K = qs.size();
  if (K == 0)
  {
    std::fprintf(stderr, "no state read from the standard input\n");
    return 2;
  }

  for (std::size_t k = 0; k < K; ++k)
  {
    pinocchio::crba(model, data, qs[k]);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    const Eigen::VectorXd b = pinocchio::nonLinearEffects(model, data, qs[k], vs[k]);
    std::printf("state %zu\nM", k);
    for (int i = 0; i < nv; ++i)
      for (int j = 0; j < nv; ++j)
        std::printf(" %.17g", data.M(i, j));
    std::printf("\nb");
    for (int i = 0; i < nv; ++i)
      std::printf(" %.17g", b[i]);
    std::printf("\n");
  }

  double checksum = 0.0;
  auto evaluate = [&](long count) {
    std::size_t k = 0;
    for (long i = 0; i < count; ++i)
    {
      pinocchio::crba(model, data, qs[k]);
      pinocchio::nonLinearEffects(model, data, qs[k], vs[k]);
      checksum += data.M(0, 0) + data.nle[0];
      if (++k == K)
        k = 0;
    }
  };
  evaluate(evaluations / 10 + 1); // warm-up: caches, branch predictors, page faults
  for (int r = 0; r < repeats; ++r)
  {
    const auto start = std::chrono::steady_clock::now();
    evaluate(evaluations);
    const auto stop = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(stop - start).count();
    std::printf("ns_per_evaluation %.6g\n", ns / static_cast<double>(evaluations));
  }
  std::printf("checksum %.17g\n", checksum);
  return 0;
}
