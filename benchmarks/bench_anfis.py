"""Benchmark smarthand's NumPy ANFIS against ANFIS packages from PyPI on index-finger inverse kinematics.

Every contender learns the same maps, the paper's index finger's joint angles
q1 and q2 [rad] from the fingertip position (x, y), on the same seeded data:
``--n-train`` uniform samples of (q1, q2) in the joint-limited box mapped
through the forward kinematics, scaled to [-1, 1] from the training range
(so that no package is penalised for unscaled inputs), and ``--n-test``
held-out samples drawn the same way. Each gets the same budget: a grid of
``--n-mfs`` membership functions (``--mf``: Gaussian or generalized bell) per input and ``--epochs`` epochs of
hybrid learning (least squares for the consequents, gradient descent for the
premises), full batch, with each package's default step size. Reported: the
held-out RMSE [rad] and the training time [s] on one core (BLAS threads are
set to 1 unless the environment says otherwise), with the ratios to ours from
the same run. A last row shows our IK defaults (inputs sqrt(1 - r/L) and the
direction, a (16, 1) grid), which is what ``ANFISIK`` uses.

Run::

    python benchmarks/bench_anfis.py [--n-train 1000] [--n-test 2000] [--n-mfs 5] [--mf gauss] [--epochs 20] [--seed 0]

Optional packages: ``pip install anfis-toolbox pyfuzzy-toolbox`` (both pure
NumPy). Missing ones are reported as "not installed", ones that fail to import
or run as "failed" with the reason.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, as in the acceptance criterion; set before NumPy loads BLAS

import argparse  # noqa: E402
import contextlib  # noqa: E402
import importlib  # noqa: E402
import importlib.metadata  # noqa: E402
import importlib.util  # noqa: E402
import io  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from smarthand.kinematics.forward import forward_kinematics  # noqa: E402
from smarthand.kinematics.ik.anfis import ANFISIK  # noqa: E402
from smarthand.learning import ANFISRegressor  # noqa: E402
from smarthand.models import paper_index  # noqa: E402

FitPredict = Callable[[np.ndarray, np.ndarray, np.ndarray, int, int, str], np.ndarray]

#: Our membership family names and each package's name for them.
MF_NAMES = {
    "gauss": {"anfis-toolbox": "gaussian", "pyfuzzy-toolbox": "gaussmf"},
    "gbell": {"anfis-toolbox": "bell", "pyfuzzy-toolbox": "gbellmf"},
}


def make_data(n_train: int, n_test: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded training and held-out sets of the index finger: targets [m], scaled inputs, joint angles [rad]."""
    finger = paper_index()
    box = finger.independent_limits
    rng = np.random.default_rng(seed)
    theta = {k: rng.uniform(box[:, 0], box[:, 1], size=(n, 2)) for k, n in (("train", n_train), ("test", n_test))}
    p = {k: forward_kinematics(finger, th @ finger.coupling_matrix.T) for k, th in theta.items()}
    lo, hi = p["train"].min(axis=0), p["train"].max(axis=0)
    scaled = {k: 2 * (v - lo) / (hi - lo) - 1 for k, v in p.items()}
    return {
        "p_train": p["train"],
        "p_test": p["test"],
        "X_train": scaled["train"],
        "X_test": scaled["test"],
        "theta_train": theta["train"],
        "theta_test": theta["test"],
    }


# --- contenders: fit on (X, y) with n_mfs MFs of family mf per input for `epochs` epochs, predict Xt ------


def ours(X, y, Xt, n_mfs, epochs, mf):
    return ANFISRegressor(n_mfs=n_mfs, mf=mf, epochs=epochs).fit(X, y).predict(Xt)


def anfis_toolbox(X, y, Xt, n_mfs, epochs, mf):
    from anfis_toolbox import ANFISRegressor as ToolboxRegressor

    model = ToolboxRegressor(
        n_mfs=n_mfs,
        mf_type=MF_NAMES[mf]["anfis-toolbox"],
        init="grid",
        optimizer="hybrid",
        epochs=epochs,
        random_state=0,
        verbose=False,
    )
    return np.asarray(model.fit(X, y).predict(Xt), dtype=float).ravel()


def pyfuzzy_toolbox(X, y, Xt, n_mfs, epochs, mf):
    from fuzzy_systems.learning.anfis import ANFIS

    # the package perturbs its initial centres with the legacy global generator: seed it for a repeatable run
    np.random.seed(0)  # noqa: NPY002
    model = ANFIS(
        n_inputs=X.shape[1],
        n_mfs=n_mfs,
        mf_type=MF_NAMES[mf]["pyfuzzy-toolbox"],
        input_ranges=[(-1.0, 1.0)] * X.shape[1],
    )
    model.fit(X, y, epochs=epochs, verbose=False)
    return np.asarray(model.predict(Xt), dtype=float).ravel()


def _import_only(module: str) -> FitPredict:
    """A contender whose import is tried (and is known to fail on Python 3, see the notes printed)."""

    def run(X, y, Xt, n_mfs, epochs, mf):
        importlib.import_module(module)
        raise RuntimeError(f"no adapter: `import {module}` works here, but this benchmark has no adapter for it")

    return run


#: (label, PyPI distribution, importable module, adapter)
CONTENDERS: list[tuple[str, str, str, FitPredict]] = [
    ("smarthand", "smarthand", "smarthand", ours),
    ("anfis-toolbox", "anfis-toolbox", "anfis_toolbox", anfis_toolbox),
    ("pyfuzzy-toolbox", "pyfuzzy-toolbox", "fuzzy_systems", pyfuzzy_toolbox),
    ("anfis", "anfis", "anfis", _import_only("anfis.anfis")),
    ("pyanfis", "pyanfis", "pyanfis", _import_only("pyanfis")),
    ("xanfis", "xanfis", "xanfis", _import_only("xanfis")),
]


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def _run(fit_predict: FitPredict, X, y, Xt, n_mfs, epochs, mf) -> tuple[np.ndarray, float]:
    start = time.perf_counter()
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        pred = fit_predict(X, y, Xt, n_mfs, epochs, mf)
    return pred, time.perf_counter() - start


def _ratio(value: float, reference: float) -> str:
    return f"{value / reference:.3g}" if np.isfinite(value) and reference > 0 else "-"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-train", type=int, default=1000)
    parser.add_argument("--n-test", type=int, default=2000)
    parser.add_argument("--n-mfs", type=int, default=5, help="membership functions per input")
    parser.add_argument("--mf", choices=sorted(MF_NAMES), default="gauss", help="membership family")
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    data = make_data(args.n_train, args.n_test, args.seed)

    print(
        f"Index-finger IK, inputs (x, y) scaled to [-1, 1]: {args.n_train} training / {args.n_test} held-out samples "
        f"(seed {args.seed}), {args.n_mfs} {args.mf} MFs per input ({args.n_mfs**2} rules), {args.epochs} epochs, "
        f"BLAS threads {os.environ['OPENBLAS_NUM_THREADS']}.\n"
    )
    header = "| package | version | output | held-out RMSE [rad] | RMSE / ours | training [s] | time / ours |"
    print(header)
    print("|---|---|---|---|---|---|---|")
    reference: dict[int, tuple[float, float]] = {}
    for label, dist, module, fit_predict in CONTENDERS:
        version = _version(dist) or "-"
        for j, name in enumerate(("q1", "q2")):
            y, yt = data["theta_train"][:, j], data["theta_test"][:, j]
            if _version(dist) is None and importlib.util.find_spec(module) is None:
                print(f"| {label} | - | {name} | not installed | - | - | - |")
                continue
            try:
                pred, seconds = _run(fit_predict, data["X_train"], y, data["X_test"], args.n_mfs, args.epochs, args.mf)
                rmse = float(np.sqrt(np.mean((pred - yt) ** 2)))
            except Exception as exc:  # a third-party package failing is a result to report, not a crash
                reason = f"{type(exc).__name__}: {exc}".replace("|", "/").splitlines()[0][:90]
                print(f"| {label} | {version} | {name} | failed ({reason}) | - | - | - |")
                continue
            if label == "smarthand":
                reference[j] = (rmse, seconds)
            ref_rmse, ref_time = reference.get(j, (np.nan, np.nan))
            print(
                f"| {label} | {version} | {name} | {rmse:.3e} | {_ratio(rmse, ref_rmse)} | {seconds:.3f} "
                f"| {_ratio(seconds, ref_time)} |"
            )

    # our inverse-kinematics defaults on the same targets: their own input transform and grid, one network per output
    finger = paper_index()
    probe = ANFISIK(finger, models=[ANFISRegressor(epochs=1).fit(np.eye(2), np.ones(2))] * 2)
    features = probe.features(data["p_train"])
    models, total = [], 0.0
    for j, name in enumerate(("q1", "q2")):
        start = time.perf_counter()
        models.append(ANFISRegressor(n_mfs=(16, 1), mf="gauss", epochs=50).fit(features, data["theta_train"][:, j]))
        seconds = time.perf_counter() - start
        total += seconds
        rmse = float(
            np.sqrt(np.mean((models[j].predict(probe.features(data["p_test"])) - data["theta_test"][:, j]) ** 2))
        )
        print(
            f"| smarthand, ANFISIK defaults: inputs (sqrt(1 - r/L), phi), 16 x 1 MFs, 50 epochs "
            f"| {_version('smarthand')} | {name} | {rmse:.3e} | {_ratio(rmse, reference[j][0])} | {seconds:.3f} "
            f"| {_ratio(seconds, reference[j][1])} |"
        )
    result = ANFISIK(finger, models=models).solve(data["p_test"])
    print(
        f"\nANFISIK defaults: fingertip position error RMS {np.sqrt(np.mean(result.position_error**2)):.2e} m, "
        f"max {result.position_error.max():.2e} m over the held-out targets; {total:.2f} s to train both networks."
    )
    print(
        "Notes: `anfis` 0.3.1 is Python 2 code (implicit relative imports, print statements) and cannot be imported "
        "on Python 3; `pyanfis` 0.1.13 fails to import on Python 3.11 (an f-string syntax of Python 3.12); `xanfis` "
        "requires PyTorch and pins numpy 1.26 / scipy 1.16, so it is not installed in the project's environment."
    )


if __name__ == "__main__":
    main()
