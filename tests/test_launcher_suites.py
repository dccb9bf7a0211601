"""Hydra's own launcher test suites against the batched launcher, as Hydra's plugins test
themselves (hydra-joblib-launcher: tests/test_joblib_launcher.py).

Their fixtures (hydra_sweep_runner, ...) come with hydra-core's pytest plugin.
LauncherTestSuite sweeps Hydra's example apps (hydra.test_utils: no apf config) through
`hydra/launcher=batched` in this process; IntegrationTestSuite runs small Hydra scripts with
it in subprocesses. A job that is no apf job is launched as the basic launcher would (the
batched launcher trains only what apf validates), so these check the plugin's Hydra side:
discovery, job numbering, directories, overrides, returns. One pool process and one writer
keep them cheap; the integration suite (a Python start-up per test) is also marked slow:
`make test` runs the launcher suite, .ci/run both (`pytest -m hydra_suite`).
"""
from __future__ import annotations

import pytest
from hydra.core.plugins import Plugins
from hydra.plugins.launcher import Launcher
from hydra.test_utils.launcher_common_tests import IntegrationTestSuite, LauncherTestSuite

from hydra_plugins.apf_batched_launcher.batched_launcher import BatchedLauncher

pytestmark = pytest.mark.hydra_suite



@pytest.fixture(autouse=True)
def _no_version_base_yet(monkeypatch):
    """Each suite test as in a fresh process: no Hydra version base chosen yet. Hydra keeps
    it process-wide, and a test file run before this one in the same worker (apf's own
    config, version_base="1.3") would leave hydra.job.chdir off for the suites' apps."""
    from hydra import version

    monkeypatch.setattr(version.VersionBase.instance(), "version_base", version._UNSPECIFIED_)


CHEAP = ["hydra.launcher.n_jobs=1", "hydra.launcher.n_plot_jobs=1", "hydra.launcher.progress=false"]


def test_discovery() -> None:
    """Hydra's plugin scan finds the launcher (hydra_plugins/ is a namespace package)."""
    assert BatchedLauncher.__name__ in [x.__name__ for x in Plugins.instance().discover(Launcher)]


@pytest.mark.parametrize("launcher_name, overrides", [("batched", CHEAP)])
class TestBatchedLauncher(LauncherTestSuite):
    """Hydra's launcher suite on hydra/launcher=batched."""


@pytest.mark.parametrize("task_launcher_cfg, extra_flags", [(
    {"defaults": [{"override hydra/launcher": "batched"},
                  {"override hydra/hydra_logging": "hydra_debug"},
                  {"override hydra/job_logging": "disabled"}],
     "hydra": {"launcher": {"n_jobs": 1, "n_plot_jobs": 1, "progress": False}}},
    ["-m"])])
@pytest.mark.slow
class TestBatchedLauncherIntegration(IntegrationTestSuite):
    """Hydra's integration suite with hydra/launcher=batched."""
