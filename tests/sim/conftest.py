"""Fixtures shared by the run's tests."""

import pytest


@pytest.fixture
def write(tmp_path):
    """write(name, text): a file of that text in the test's folder; its path."""

    def _write(name, text):
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write
