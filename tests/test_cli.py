import json
import subprocess
import sys


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "aersom_twin.cli", *args], capture_output=True, text=True, timeout=120)


def test_workspace_json_is_one_object_within_paper_tolerance():
    r = run_cli("experiment", "workspace", "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["experiment"] == "workspace"
    assert rep["paper"] == {"length_mm": 138, "width_mm": 158, "height_mm": 42}
    for k, v in rep["paper"].items():
        assert abs(rep[k] / v - 1) <= 0.10


def test_help_lists_subcommands_and_usage_error_is_2():
    r = run_cli("--help")
    assert r.returncode == 0 and "experiment" in r.stdout
    assert run_cli("no-such-command").returncode == 2


def test_unknown_experiment_is_a_clear_error():
    r = run_cli("experiment", "nope")
    assert r.returncode == 1 and "unknown experiment 'nope'" in r.stderr and "Traceback" not in r.stderr


def test_bad_paper_settings_are_a_clear_error_before_any_run():
    import os

    for env, words in (({"AERSOM_PAPER_WORKERS": "abc"}, "AERSOM_PAPER_WORKERS must be an integer >= 1, got 'abc'"),
                       ({"AERSOM_PAPER_SEEDS": "0"}, "AERSOM_PAPER_SEEDS must be an integer >= 1"),
                       ({"AERSOM_PAPER_FROM": "/nonexistent/report.json"}, "cannot read the report /nonexistent/report.json")):
        r = subprocess.run([sys.executable, "-m", "aersom_twin.cli", "experiment", "paper", "--json"], capture_output=True,
                           text=True, timeout=120, env={**os.environ, **env})
        assert r.returncode == 1 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert r.stdout == ""
