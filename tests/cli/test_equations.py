"""``smarthand equations``: the equations of motion as text and as LaTeX."""

from smarthand.cli.main import main


def test_equations_text_and_latex(capsys):
    assert main(["equations", "--finger", "thumb"]) == 0
    text = capsys.readouterr().out
    assert "M11 = I1 + I2 + m1*r1**2 + m2*(L1**2 + 2*L1*r2*cos(q2) + r2**2)" in text
    assert "G2 = g*m2*r2*cos(q1 + q2)" in text
    assert main(["equations", "--finger", "index", "--format", "latex"]) == 0
    latex = capsys.readouterr().out
    assert r"\begin{align}" in latex and "M_{33}" in latex
