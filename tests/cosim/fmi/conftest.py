"""Fixtures of the FMI tooling tests."""
import pytest

from .tiny_loop import build_tiny_fmus


@pytest.fixture(scope="session")
def tiny_fmus(tmp_path_factory):
    """{"plant": path, "controller": path}: the two tiny FMUs of tiny_loop, built once per session."""
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus"))
