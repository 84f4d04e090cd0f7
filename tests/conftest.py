import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# The CI machine is small and shared: no per-example deadlines, and slow data generation is not a failure.
settings.register_profile("tage", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("tage")

def pytest_configure(config):
    config.addinivalue_line("markers", "extra(name, ...): needs these optional extras; skipped when one is missing")


def pytest_runtest_setup(item):
    """``@pytest.mark.extra("nlp")`` (or a module's ``pytestmark``): skip cleanly, naming the extra, on a machine
    without it, exactly as the toolkit itself decides that an extra is missing (tage_data.extras.require)."""
    from tage_data.extras import MissingExtraError, require

    for mark in item.iter_markers("extra"):
        for extra in mark.args:
            try:
                require(extra)
            except MissingExtraError as e:
                pytest.skip(f"needs the {extra} extra: {e.fix}")


os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
RELEASE = SHARED / "corpora" / "tage-release"
HOUSEHOLD = REPO / "corpora" / "household" / "corpus"


@pytest.fixture(scope="session")
def release_dir() -> Path:
    if not (RELEASE / "data" / "train.csv").exists():
        pytest.skip("../shared/corpora/tage-release is absent")
    return RELEASE


@pytest.fixture(scope="session")
def imported_release(release_dir, tmp_path_factory) -> Path:
    from tage_data.converters.release import import_release

    out = tmp_path_factory.mktemp("release") / "corpus"
    import_release(release_dir, out)
    return out


class CliResult:
    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err

    def __iter__(self):  # code, out, err = tage(...)
        return iter((self.code, self.out, self.err))

    def __getitem__(self, i: int):
        return (self.code, self.out, self.err)[i]


@pytest.fixture
def tage(capsys, monkeypatch):
    """Run the real `tage` entry point in-process: tage("validate", path) -> CliResult(code, out, err)."""
    from tage_data.cli import main

    def run(*args) -> CliResult:
        monkeypatch.setattr(sys, "argv", ["tage", *map(str, args)])
        capsys.readouterr()
        code = 0
        try:
            main()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        out, err = capsys.readouterr()
        return CliResult(code, out, err)

    return run
