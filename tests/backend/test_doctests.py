"""The doctests of the back end's naming, escaping and formatting helpers."""

import doctest

import pytest

from dagc.backend import emit, kernels, names, printer


@pytest.mark.parametrize("module", [names, kernels, emit, printer], ids=lambda m: m.__name__)
def test_doctests(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
