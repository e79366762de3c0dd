"""The one executor loop of sweeps and comparisons, and the one step loop of runs, without SUMO."""

import json

import pytest

from sumo_hov.analysis.tables import ROWS
from sumo_hov.experiments import execute
from sumo_hov.experiments.runner import advance
from sumo_hov.files import OutputError
from sumo_hov.model.params import ConfigError
from sumo_hov.sumo.session import SumoError


def _row(run_id: str, status: str = "done") -> dict:
    return {"run_id": run_id, "status": status, "t_ave_s": 0.1}


def test_a_recorded_run_is_one_with_a_row_and_with_retry_failed_only_a_finished_one(tmp_path):
    (tmp_path / ROWS).mkdir()
    for row in (_row("a"), _row("b", "failed")):
        (tmp_path / ROWS / f"{row['run_id']}.json").write_text(json.dumps(row))
    assert execute.recorded(tmp_path, ["a", "b", "c"]) == {"a", "b"}
    assert execute.recorded(tmp_path, ["a", "b", "c"], retry_failed=True) == {"a"}
    assert execute.recorded(tmp_path / "nothing", ["a"]) == set()


def test_every_row_is_written_as_its_run_ends_and_the_failed_ones_are_counted(tmp_path):
    def run(specs, timeout_s):
        assert timeout_s == 60.0
        return [_row(spec["id"], "failed" if spec["id"] == "b" else "done") for spec in specs]

    failed = execute.run_rows(tmp_path, [{"id": "a"}, {"id": "b"}], 60.0, run, progress=False)
    assert failed == 1
    assert sorted(p.stem for p in (tmp_path / ROWS).glob("*.json")) == ["a", "b"]


def test_a_row_that_cannot_be_written_is_an_output_error_that_names_the_run(tmp_path, monkeypatch):
    def full_disk(out, row):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(execute, "write_row", full_disk)
    with pytest.raises(OutputError, match="cannot write the row of run a .*No space left.*a restart runs the rest"):
        execute.run_rows(tmp_path, [{}], 60.0, lambda specs, t: [_row("a")], progress=False)


def test_the_local_pool_is_made_only_when_there_are_runs(monkeypatch):
    monkeypatch.setattr(execute.executors, "local_executor", lambda jobs: pytest.fail("a pool for no run"))
    assert list(execute.executor_for(None, None, False, default_jobs=2)([], 60.0)) == []
    made = []
    monkeypatch.setattr(execute.executors, "local_executor", lambda jobs: made.append(jobs) or (lambda s, t: []))
    execute.executor_for(None, None, False, default_jobs=2)([{}], 60.0)
    execute.executor_for(3, None, False, default_jobs=2)([{}], 60.0)
    assert made == [2, 3]


@pytest.mark.parametrize(("jobs", "dask", "needle"), [(0, None, "--jobs"), (None, "htp://x:1", "--dask")])
def test_bad_executor_options_are_refused_before_anything_runs(jobs, dask, needle):
    with pytest.raises(ConfigError, match=needle):
        execute.executor_for(jobs, dask, False, default_jobs=1)


class _Session:
    def __init__(self, fail_at: int = -1):
        self.steps, self.fail_at = 0, fail_at

    def step(self):
        if self.steps == self.fail_at:
            raise RuntimeError("boom")
        self.steps += 1

    def time(self):
        return self.steps * 0.1


def test_the_phases_run_in_order_after_every_step():
    session, seen = _Session(), []
    advance(session, 3, [lambda: seen.append(("ctrl", session.steps)), lambda: seen.append(("obs", session.steps))])
    assert seen == [("ctrl", 1), ("obs", 1), ("ctrl", 2), ("obs", 2), ("ctrl", 3), ("obs", 3)]


def test_a_step_sumo_fails_is_a_sumo_error_that_names_the_simulated_time():
    with pytest.raises(SumoError, match=r"step at t = 0\.2 s: boom"):
        advance(_Session(fail_at=2), 5, [])
