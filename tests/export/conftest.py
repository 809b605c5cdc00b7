"""Fixtures of the C-export tests: the generated controllers, compiled once per session (needs a C compiler)."""

import pytest
from c_harness import Built

from smarthand.export.c_build import host_compiler


@pytest.fixture(scope="session")
def built(paper, tmp_path_factory):
    """`Built` controllers of the paper's scenario (a C compiler is needed: skipped without one)."""
    if host_compiler() is None:
        pytest.skip("no C compiler (cc or gcc) on the PATH: the generated C cannot be built here")
    return Built(paper, tmp_path_factory.mktemp("c_export"))
