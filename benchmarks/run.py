"""Run every benchmark of the compiled engine and print one table: figure, target, baseline of the same run, ratio.

Run::

    python benchmarks/run.py [--quick] [--skip-reproduce] [--skip-study] [--with-anfis] [--markdown FILE]

``--quick`` uses fewer repeats and smaller batches (a smoke test, not the
figures to quote); ``--skip-reproduce`` leaves out the four ``smarthand
reproduce`` subprocesses (about two minutes); ``--with-anfis`` also runs
``bench_anfis.py`` (inverse kinematics; optional packages). Timings are
medians of repeats after warm-up. The machine is shared: the share of CPU time
others used while we measured is printed with the table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import machine, markdown_table, steal_fraction  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller batches")
    parser.add_argument("--skip-reproduce", action="store_true", help="leave out the `smarthand reproduce` timings")
    parser.add_argument("--skip-study", action="store_true", help="leave out the 10,000-run robustness study")
    parser.add_argument("--with-anfis", action="store_true", help="also run bench_anfis.py")
    parser.add_argument("--markdown", help="also write the table to this file")
    args = parser.parse_args()

    import bench_c_export
    import bench_engine
    import bench_grasp
    import bench_hand
    import bench_reproduce
    import bench_riccati
    import bench_study
    import bench_user

    info = machine()
    others_before = steal_fraction()
    for k, v in info.items():
        print(f"{k}: {v}")
    print(f"share of the machine's CPU used by others just before the run: {100 * others_before:.0f} %\n")
    start = time.perf_counter()
    rows = []
    print("== Riccati")
    rows += bench_riccati.run(args.quick)
    print("== engine")
    rows += bench_engine.run(args.quick)
    print("== what a user calls, end to end")
    rows += bench_user.run(args.quick)
    print("== the spatial hand (issue 13)")
    rows += bench_hand.run(args.quick)
    print("== grasping with contact, MuJoCo (issue 14)")
    rows += bench_grasp.run(args.quick)
    print("== the controller as C (issue 15)")
    rows += bench_c_export.run(args.quick)
    if not args.skip_reproduce:
        print("== smarthand reproduce")
        rows += bench_reproduce.run(args.quick)
    if not args.skip_study:
        print("== robustness study")
        rows += bench_study.run(args.quick)
    if args.with_anfis:
        print("== ANFIS (bench_anfis.py)")
        subprocess.run([sys.executable, str(HERE / "bench_anfis.py")], check=False)
    others_after = steal_fraction()
    print(f"\nall benchmarks: {time.perf_counter() - start:.0f} s wall\n")
    for row in rows:
        print(row.line())
    table = markdown_table(rows)
    print()
    print(table)
    footer = (
        f"\nMachine: {info['cpu']}, {info['cores']} cores; Python {info['python']}, NumPy {info['numpy']}, "
        f"SciPy {info['scipy']}, Numba {info['numba']}. CPU used by others around the run: "
        f"{100 * others_before:.0f} % before, {100 * others_after:.0f} % after."
    )
    print(footer)
    if args.markdown:
        Path(args.markdown).write_text(table + "\n" + footer + "\n", encoding="utf-8")
    return 0 if all(r.met is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
