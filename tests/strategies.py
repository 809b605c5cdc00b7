"""Hypothesis strategies shared by the test modules (``from strategies import ...``)."""

import numpy as np
from hypothesis import strategies as st

from smarthand import Finger

N_LINKS = st.integers(1, 4)
#: Centre-of-mass positions as fractions of the link: the ends, or 1e-3..1 (no denormal-size levers).
FRACTIONS = st.one_of(st.just(0.0), st.just(1.0), st.floats(1e-3, 1.0))
#: Gravity off, or 0.1-20 m/s^2 (no denormal g).
GRAVITY = st.one_of(st.just(0.0), st.floats(0.1, 20.0))


@st.composite
def fingers(draw, n=N_LINKS):
    """Random valid fingers: lengths 5 mm-0.2 m, masses 1 g-0.5 kg, I = m L^2 u with u in [1e-3, 0.5]."""
    k = draw(n)
    lengths = draw(st.lists(st.floats(0.005, 0.2), min_size=k, max_size=k))
    masses = draw(st.lists(st.floats(0.001, 0.5), min_size=k, max_size=k))
    u = draw(st.lists(st.floats(1e-3, 0.5), min_size=k, max_size=k))
    fractions = draw(st.lists(FRACTIONS, min_size=k, max_size=k))
    return Finger(
        name="random",
        lengths=tuple(lengths),
        masses=tuple(masses),
        inertias=tuple(m * L * L * x for m, L, x in zip(masses, lengths, u, strict=True)),
        com=tuple(f * L for f, L in zip(fractions, lengths, strict=True)),
        joint_limits=((-np.pi, np.pi),) * k,
        base=(draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.1, 0.1))),
    )
