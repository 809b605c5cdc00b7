"""The generated C cross-compiled for the Cortex-M4F: it compiles warning-free, holds no mutable data, and in
float32 needs no software double arithmetic.

Oracles: ``arm-none-eabi-size`` and ``-nm`` on the objects and on a minimal linked firmware. Skipped where the
toolchain is not installed (Debian: ``apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi``).
"""

import pytest

from smarthand.export.c_build import arm_toolchain, cross_compile, link_for_m4
from smarthand.export.c_code import C_CONTROLLERS, PRECISIONS, export_c

pytestmark = pytest.mark.skipif(
    arm_toolchain() is None,
    reason="the arm-none-eabi toolchain is not installed (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)",
)


@pytest.mark.parametrize("precision", list(PRECISIONS))
@pytest.mark.parametrize("controller", C_CONTROLLERS)
@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_each_controller_compiles_for_the_m4_with_constant_data_only(paper, tmp_path, finger, controller, precision):
    ex = export_c(paper, finger, controller, precision=precision)
    s = cross_compile(ex, tmp_path)
    assert (s.data, s.bss) == (0, 0)
    assert 0 < s.text < 8192
    assert s.rodata >= ex.table_bytes  # the table (and the literals the compiler keeps there)
    if controller == "lqr":
        assert s.rodata <= ex.table_bytes + 1024


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_float64_pulls_in_software_doubles_and_float32_does_not(paper, tmp_path, finger):
    d = link_for_m4(export_c(paper, finger, "lqr_inf"), tmp_path / "d")
    f = link_for_m4(export_c(paper, finger, "lqr_inf", precision="float32"), tmp_path / "f")
    assert {"__aeabi_dmul", "__aeabi_dadd"} <= set(d.undefined)
    assert not any(name.startswith("__aeabi_d") for name in f.undefined)
    assert set(f.undefined) <= {"sinf", "cosf", "sincosf"}
    assert d.soft_double_bytes > 1000 and f.soft_double_bytes == 0
    assert d.sizes.text > f.sizes.text


@pytest.mark.parametrize("precision", list(PRECISIONS))
def test_a_spatial_finger_compiles_for_the_m4_with_constant_data_only(tmp_path, precision):
    from smarthand.export.c_code import export_hand_c

    ex = export_hand_c("anatomical", "index", "lqr", precision=precision, gain_tol=1e-6)
    s = cross_compile(ex, tmp_path)
    assert (s.data, s.bss) == (0, 0) and ex.table_bytes <= s.rodata <= ex.table_bytes + 1024


@pytest.mark.parametrize("precision", list(PRECISIONS))
@pytest.mark.parametrize("controller", C_CONTROLLERS)
@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_a_step_needs_a_small_static_stack(paper, tmp_path, finger, controller, precision):
    # oracle: the compiler's own stack report (-fstack-usage): static (no alloca, no variable-length array)
    # and bounded; docs/embedded.md's RAM table quotes these numbers (at most 544 bytes here)
    from smarthand.export.c_build import M4_FLAGS

    cross_compile(
        export_c(paper, finger, controller, precision=precision), tmp_path, flags=(*M4_FLAGS, "-fstack-usage")
    )
    (report,) = tmp_path.glob("*.su")
    lines = {line.split("\t")[0].rsplit(":", 1)[-1]: line.split("\t")[1:] for line in report.read_text().splitlines()}
    size, kind = lines[f"smarthand_{finger}_step"]
    assert kind == "static" and 0 < int(size) <= 1024
