"""Test-wide settings: no display, one BLAS thread (tests run beside each other on 2 cores);
the ``fakes`` fixture (the pipeline with the stand-in stages of ``pipeline_fakes``)."""

import os

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("ROPEFEM_QUIET", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture
def fakes(tmp_path, monkeypatch):
    """Run the pipeline with the cheap stand-in stages; returns the folder of their work logs."""
    fake_dir = tmp_path / "fake"
    fake_dir.mkdir()
    monkeypatch.setenv("ROPEFEM_STAGES", "pipeline_fakes")
    monkeypatch.setenv("ROPEFEM_FAKE_DIR", str(fake_dir))
    monkeypatch.setenv("ROPEFEM_CACHE", str(tmp_path / "cache"))
    return fake_dir
