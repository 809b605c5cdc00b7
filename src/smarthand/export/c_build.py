"""Build helpers for the generated C: write it, compile it for this machine and call it, cross-compile and size it.

The one module of `smarthand.export` that touches files and runs programs; the tests and the benchmark use
it, the command line does not (``smarthand export c`` only writes the text of `smarthand.export.c_code`).

* `write_sources` writes a `CExport`'s header and source into a directory;
* `build_shared_library` compiles them with the system C compiler (strict C99, every warning an error) into
  a shared library, and `load_controller` wraps it through `ctypes` as a `CController`;
* `cross_compile` compiles them for the ARM Cortex-M4F with ``arm-none-eabi-gcc`` (`M4_FLAGS`) and reads the
  sizes of ``.text``, ``.rodata``, ``.data`` and ``.bss`` with ``arm-none-eabi-size``; `link_for_m4` links
  them with a minimal ``main`` against newlib and reports what the step pulls in from the C and floating-point
  libraries (``__aeabi_dmul`` and friends in float64, ``sinf``/``cosf`` in float32);
* `host_step_time` times the step on this machine in a C loop (no Python in the timing).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError
from smarthand.export.c_code import CExport

__all__ = [
    "HOST_FLAGS",
    "M4_FLAGS",
    "CController",
    "M4Link",
    "SectionSizes",
    "arm_toolchain",
    "build_shared_library",
    "cross_compile",
    "host_compiler",
    "host_step_time",
    "link_for_m4",
    "load_controller",
    "write_sources",
]

#: Flags of the host build: strict C99, every warning an error.
HOST_FLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Wshadow", "-Werror", "-O2", "-fPIC", "-shared")
#: Flags of the Cortex-M4F build (single-precision FPU, hard-float ABI).
M4_FLAGS = (
    "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2", "-std=c99", "-Wall", "-Wextra",
    "-Werror",
)  # fmt: skip


def host_compiler() -> str | None:
    """The system C compiler (``cc`` or ``gcc`` on the PATH), or None."""
    return shutil.which("cc") or shutil.which("gcc")


def arm_toolchain() -> dict[str, str] | None:
    """Paths of ``arm-none-eabi-gcc``, ``-size`` and ``-nm``, or None if any is missing."""
    tools = {name: shutil.which(f"arm-none-eabi-{name}") for name in ("gcc", "size", "nm")}
    return None if any(v is None for v in tools.values()) else tools  # type: ignore[return-value]


def write_sources(export: CExport, directory: Path) -> tuple[Path, Path]:
    """Write the header and source of `export` into `directory` (created if needed); their paths.

    Parameters
    ----------
    export : CExport
    directory : Path
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    h, c = directory / export.header_name, directory / export.source_name
    h.write_text(export.header, encoding="utf-8")
    c.write_text(export.source, encoding="utf-8")
    return h, c


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SmarthandError(f"{Path(cmd[0]).name} failed ({proc.returncode}): {proc.stderr.strip()[:2000]}")
    return proc.stdout


def build_shared_library(export: CExport, directory: Path) -> Path:
    """Compile `export` with the system C compiler (`HOST_FLAGS`) into ``directory/lib<name>.so``.

    Parameters
    ----------
    export : CExport
    directory : Path
        Where the sources and the library are written.

    Returns
    -------
    Path
        The shared library.

    Raises
    ------
    SmarthandError
        Without a C compiler, or if the code does not compile warning-free.
    """
    cc = host_compiler()
    if cc is None:
        raise SmarthandError("no C compiler: `cc` or `gcc` must be on the PATH to build the generated C")
    _, c = write_sources(export, directory)
    lib = Path(directory) / f"lib{c.stem}_{export.controller}_{export.precision}.so"
    _run([cc, *HOST_FLAGS, str(c), "-o", str(lib), "-lm"])
    return lib


class CController:
    """The generated controller, called through `ctypes`: `init` and `step` as the C API defines them.

    Parameters
    ----------
    library : Path
        A shared library built by `build_shared_library` from `export`.
    export : CExport
        What it was built from (names, joints, precision, the state struct's layout).
    """

    def __init__(self, library: Path, export: CExport) -> None:
        self.export = export
        self.n = export.n
        real = ctypes.c_double if export.precision == "float64" else ctypes.c_float
        self._dtype = np.float64 if export.precision == "float64" else np.float32
        ctype = {"double": ctypes.c_double, "float": ctypes.c_float, "int": ctypes.c_int}
        fields = [(name, ctype[t] * length if length > 1 else ctype[t]) for name, t, length in export.state_fields]
        self._State = type("State", (ctypes.Structure,), {"_fields_": fields})
        self._lib = ctypes.CDLL(str(library))
        f = export.finger
        self._init = getattr(self._lib, f"smarthand_{f}_init")
        self._init.argtypes = [ctypes.POINTER(self._State)]
        self._init.restype = None
        self._step = getattr(self._lib, f"smarthand_{f}_step")
        arr = np.ctypeslib.ndpointer(dtype=self._dtype, ndim=1, flags="C_CONTIGUOUS")
        self._step.argtypes = [ctypes.POINTER(self._State), real, real, arr, arr, arr, arr, arr, arr]
        self._step.restype = None
        self.state = self._State()
        self._tau = np.zeros(self.n, dtype=self._dtype)
        self.init()

    def init(self) -> None:
        """``smarthand_<finger>_init`` on this wrapper's state."""
        self._init(ctypes.byref(self.state))

    @property
    def z(self) -> NDArray[np.float64]:
        """The PID's integral in the state [rad s], shape (n,) (PID only)."""
        return np.array(self.state.z[:], dtype=float)

    @z.setter
    def z(self, value: ArrayLike) -> None:
        for i, v in enumerate(np.asarray(value, dtype=float)):
            self.state.z[i] = float(v)

    def step(self, t: float, dt: float, q, dq, q_des, dq_des, ddq_des) -> NDArray[np.float64]:
        """``smarthand_<finger>_step``: the torque [N m], shape (n,), as float64 (its values in the C precision).

        Parameters
        ----------
        t, dt : float
            Time and control period [s].
        q, dq, q_des, dq_des, ddq_des : array_like, shape (n,)
            [rad, rad/s, rad, rad/s, rad/s^2].
        """
        args = [np.ascontiguousarray(v, dtype=self._dtype) for v in (q, dq, q_des, dq_des, ddq_des)]
        self._step(ctypes.byref(self.state), t, dt, *args, self._tau)
        return self._tau.astype(float)


def load_controller(library: Path, export: CExport) -> CController:
    """The controller of `library` (built from `export`), its state initialised.

    Parameters
    ----------
    library : Path
    export : CExport
    """
    return CController(library, export)


@dataclass(frozen=True)
class SectionSizes:
    """Bytes of the sections of one compiled object (``arm-none-eabi-size -A``).

    Attributes
    ----------
    text, rodata, data, bss : int
        Code; constant data (the gains, the table, the model's literals); initialised and zeroed mutable data.
    """

    text: int
    rodata: int
    data: int
    bss: int


def _sections(size_tool: str, path: Path) -> dict[str, int]:
    out = _run([size_tool, "-A", str(path)])
    sizes: dict[str, int] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            base = "." + parts[0].split(".")[1]  # .text.foo -> .text (with -ffunction-sections)
            sizes[base] = sizes.get(base, 0) + int(parts[1])
    return sizes


def cross_compile(export: CExport, directory: Path, *, flags: tuple[str, ...] = M4_FLAGS) -> SectionSizes:
    """Compile `export` for the Cortex-M4F and measure its object's sections.

    Parameters
    ----------
    export : CExport
    directory : Path
        Where the sources and the object are written.
    flags : tuple of str
        Compiler flags (default `M4_FLAGS`).

    Raises
    ------
    SmarthandError
        Without the ``arm-none-eabi`` toolchain, or if the code does not compile warning-free.
    """
    tools = arm_toolchain()
    if tools is None:
        raise SmarthandError("the arm-none-eabi toolchain (gcc, size, nm) is not on the PATH")
    _, c = write_sources(export, directory)
    obj = Path(directory) / f"{c.stem}_{export.controller}_{export.precision}.o"
    _run([tools["gcc"], *flags, "-c", str(c), "-o", str(obj)])
    s = _sections(tools["size"], obj)
    return SectionSizes(
        text=s.get(".text", 0), rodata=s.get(".rodata", 0), data=s.get(".data", 0), bss=s.get(".bss", 0)
    )


@dataclass(frozen=True)
class M4Link:
    """A minimal firmware (``main`` calling init and one step) linked for the Cortex-M4F against newlib.

    Attributes
    ----------
    sizes : SectionSizes
        Of the linked image (unused sections collected: ``-ffunction-sections -Wl,--gc-sections``).
    undefined : tuple of str
        What the controller's object calls outside itself (``arm-none-eabi-nm -u``): the run-time library
        functions it pulls in.
    library_bytes : tuple of (str, int)
        Each function and object of the image that is not the controller's or the ``main``'s, with its size in
        bytes (``nm -S``), largest first: the cost of what was pulled in. Aliases of one address are one entry,
        their names joined by ``" = "``.
    """

    sizes: SectionSizes
    undefined: tuple
    library_bytes: tuple

    @property
    def soft_double_bytes(self) -> int:
        """Bytes of the software double-precision arithmetic (libgcc's ``__aeabi_d*``, ``__*df*`` routines)."""
        return sum(v for k, v in self.library_bytes if "__aeabi_d" in k or "df" in k)


_MAIN = """\
#include "{header}"
/* a minimal firmware: inputs the compiler cannot fold, one step, an output it cannot drop */
volatile {real} smarthand_in[5 * {N}];
volatile {real} smarthand_out[{N}];
int main(void)
{{
    {f}_state s;
    {real} x[5][{N}], tau[{N}];
    int i, j;
    {f}_init(&s);
    for (i = 0; i < 5; ++i) {{
        for (j = 0; j < {N}; ++j) {{
            x[i][j] = smarthand_in[i * {N} + j];
        }}
    }}
    {f}_step(&s, smarthand_in[0], smarthand_in[1], x[0], x[1], x[2], x[3], x[4], tau);
    for (j = 0; j < {N}; ++j) {{
        smarthand_out[j] = tau[j];
    }}
    return 0;
}}
"""


def link_for_m4(export: CExport, directory: Path, *, flags: tuple[str, ...] = M4_FLAGS) -> M4Link:
    """Link `export` with a minimal ``main`` for the Cortex-M4F (newlib, ``nosys.specs``) and size the image.

    Parameters
    ----------
    export : CExport
    directory : Path
        Where the sources, objects and image are written.
    flags : tuple of str
        Compiler flags (default `M4_FLAGS`).

    Returns
    -------
    M4Link
    """
    tools = arm_toolchain()
    if tools is None:
        raise SmarthandError("the arm-none-eabi toolchain (gcc, size, nm) is not on the PATH")
    directory = Path(directory)
    _, c = write_sources(export, directory)
    real = "double" if export.precision == "float64" else "float"
    main = directory / f"main_{export.finger}_{export.controller}_{export.precision}.c"
    main.write_text(
        _MAIN.format(header=export.header_name, real=real, N=export.n, f=f"smarthand_{export.finger}"),
        encoding="utf-8",
    )
    stem = f"{c.stem}_{export.controller}_{export.precision}"
    obj = directory / f"{stem}.o"
    elf = directory / f"{stem}.elf"
    sections = ("-ffunction-sections", "-fdata-sections")
    _run([tools["gcc"], *flags, *sections, "-c", str(c), "-o", str(obj)])
    undefined = tuple(line.split()[-1] for line in _run([tools["nm"], "-u", str(obj)]).splitlines() if line.strip())
    _run([tools["gcc"], *flags, *sections, f"-I{directory}", str(main), str(obj), "--specs=nosys.specs",
          "-Wl,--gc-sections", "-lm", "-o", str(elf)])  # fmt: skip
    s = _sections(tools["size"], elf)
    defined = _run([tools["nm"], "--defined-only", str(obj)]).splitlines()
    own = {line.split()[-1] for line in defined if line.strip()} | {"main", "smarthand_in", "smarthand_out"}
    # one entry per address: libgcc's aliases (__aeabi_dadd = __adddf3, the weak __aeabi_dmul = __muldf3) once
    at: dict[str, tuple[list[str], int]] = {}
    for line in _run([tools["nm"], "-S", "--size-sort", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTrRdDbBWwVv" and parts[3] not in own:
            names, _ = at.setdefault(parts[0], ([], int(parts[1], 16)))
            names.append(parts[3])
    library = {" = ".join(sorted(names)): size for names, size in at.values()}
    return M4Link(
        sizes=SectionSizes(
            text=s.get(".text", 0), rodata=s.get(".rodata", 0), data=s.get(".data", 0), bss=s.get(".bss", 0)
        ),
        undefined=undefined,
        library_bytes=tuple(sorted(library.items(), key=lambda kv: (-kv[1], kv[0]))),
    )


_TIMER = """\
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{header}"
/* times `reps` steps at a drifting state (q[0] grows by 1e-9 rad a step, as the engine's torque_loop) */
int main(int argc, char **argv)
{{
    long reps = argc > 1 ? atol(argv[1]) : 1000000L, r;
    {f}_state s;
    {real} q[{N}], dq[{N}], qd[{N}], dqd[{N}], ddqd[{N}], tau[{N}], acc = 0;
    struct timespec a, b;
    int j;
    for (j = 0; j < {N}; ++j) {{
        q[j] = ({real})(0.3 + 0.1 * j); dq[j] = ({real})0.02; qd[j] = ({real})(0.31 + 0.1 * j);
        dqd[j] = ({real})0.01; ddqd[j] = ({real})0.1;
    }}
    {f}_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (r = 0; r < reps; ++r) {{
        q[0] += ({real})1e-9;
        {f}_step(&s, ({real})({t}), ({real})1e-3, q, dq, qd, dqd, ddqd, tau);
        acc += tau[0];
    }}
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.6f %.17g\\n", ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)reps,
           (double)acc);
    return 0;
}}
"""


def host_step_time(export: CExport, directory: Path, *, reps: int = 1_000_000, t: float = 1.0) -> float:
    """Nanoseconds per step of `export` on this machine: a C loop of `reps` steps (``-O2``), timed inside.

    Parameters
    ----------
    export : CExport
    directory : Path
        Where the sources and the timing program are written.
    reps : int
        Steps timed.
    t : float
        The time passed to every step [s] (the LQR reads its table there).

    Returns
    -------
    float
        [ns].
    """
    cc = host_compiler()
    if cc is None:
        raise SmarthandError("no C compiler: `cc` or `gcc` must be on the PATH to build the generated C")
    directory = Path(directory)
    _, c = write_sources(export, directory)
    real = "double" if export.precision == "float64" else "float"
    main = directory / f"timer_{export.finger}_{export.controller}_{export.precision}.c"
    main.write_text(
        _TIMER.format(header=export.header_name, real=real, N=export.n, f=f"smarthand_{export.finger}", t=repr(t)),
        encoding="utf-8",
    )
    exe = directory / main.stem
    _run([cc, "-std=c99", "-O2", f"-I{directory}", str(main), str(c), "-o", str(exe), "-lm"])
    return float(_run([str(exe), str(int(reps))]).split()[0])
