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
                       ({"AERSOM_PAPER_FROM": "/nonexistent/report.json"},
                        "cannot read the report /nonexistent/report.json")):
        r = subprocess.run([sys.executable, "-m", "aersom_twin.cli", "experiment", "paper", "--json"],
                           capture_output=True, text=True, timeout=120, env={**os.environ, **env})
        assert r.returncode == 1 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert r.stdout == ""


def test_replay_of_a_folder_or_an_unreadable_file_is_one_line(tmp_path, monkeypatch, capsys):
    r = run_cli("replay", str(tmp_path))
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip() == f"aersom-twin: {tmp_path}: cannot read it (Is a directory)"
    from aersom_twin import cli
    from aersom_twin.recording import reader

    f = tmp_path / "run.mcap"
    f.write_bytes(b"")

    def no_permission(path, *a, **k):  # tests run as root, where chmod 000 still reads
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(reader, "open", no_permission, raising=False)
    assert cli.main(["replay", str(f)]) == 1
    assert capsys.readouterr().err.strip() == f"aersom-twin: {f}: cannot read it (Permission denied)"


def test_a_bug_inside_an_experiment_keeps_its_traceback(monkeypatch):
    """Only bad input (ExperimentInputError) is one line; a ValueError from the code itself (a numpy
    shape error, a non-finite wrench) after a long run is a bug and must not be reduced to one line."""
    import types

    import pytest

    from aersom_twin import cli, experiments
    from aersom_twin.experiments.paper import ExperimentInputError

    def bug(seed=0, robot=None):
        raise ValueError("operands could not be broadcast together with shapes (3,) (4,)")

    monkeypatch.setattr(experiments, "load", lambda name: types.SimpleNamespace(run=bug, render=str))
    with pytest.raises(ValueError, match="broadcast"):
        cli.main(["experiment", "workspace"])
    assert issubclass(ExperimentInputError, ValueError)


def _no_pool(*a, **k):
    raise AssertionError("a run started before the bad setting was reported")


def test_unknown_paper_names_and_malformed_reports_are_one_line_before_any_run(tmp_path, monkeypatch, capsys):
    from aersom_twin import cli
    from aersom_twin.experiments import paper

    monkeypatch.setattr(paper, "ProcessPoolExecutor", _no_pool)
    for var in ("AERSOM_PAPER_ONLY", "AERSOM_PAPER_VARIANTS", "AERSOM_PAPER_FROM", "AERSOM_PAPER_SEEDS"):
        monkeypatch.delenv(var, raising=False)
    # experiment paper flies max(N, 20) seeds (report.paper): a reused report holds all of them
    good = {"experiment": "paper", "seeds": list(range(20)), "rows": [], "missions": {}, "bench": {}}
    reports = {"list.json": [good], "norows.json": {**good, "rows": [{"quantity": "length", "agrees": True}]},
               "missions.json": {**good, "missions": {"peg_in_hole": {"success": True}}},
               "inner.json": {**good, "missions": {"peg_in_hole": [7]}}}
    for name, rep in reports.items():
        (tmp_path / name).write_text(json.dumps(rep))
    cases = [({"AERSOM_PAPER_ONLY": "workspace, bogus"},
              "AERSOM_PAPER_ONLY: unknown name(s) 'bogus'; allowed: workspace, "),
             ({"AERSOM_PAPER_ONLY": " , "}, "AERSOM_PAPER_ONLY: no name in"),
             ({"AERSOM_PAPER_VARIANTS": "bogus"},
              "AERSOM_PAPER_VARIANTS: unknown name(s) 'bogus'; allowed: line_grasp, "),
             ({"AERSOM_PAPER_FROM": str(tmp_path / "list.json")}, "report (got a JSON list)"),
             ({"AERSOM_PAPER_FROM": str(tmp_path / "norows.json")},
              "'rows' must be a list of objects with the keys experiment"),
             ({"AERSOM_PAPER_FROM": str(tmp_path / "missions.json")}, "'missions'['peg_in_hole'] must be a list of 20"),
             ({"AERSOM_PAPER_FROM": str(tmp_path / "inner.json")}, "'missions'['peg_in_hole'] must be a list of 20")]
    for env, words in cases:
        with monkeypatch.context() as m:
            m.setenv("AERSOM_PAPER_SEEDS", "1")
            for k, v in env.items():
                m.setenv(k, v)
            assert cli.main(["experiment", "paper", "--json"]) == 1, env
            out = capsys.readouterr()
            assert out.out == "" and out.err.count("\n") == 1 and words in out.err, (env, out.err)
            assert out.err.startswith("aersom-twin: experiment paper: ")
            if "FROM" in str(env):
                assert f"AERSOM_PAPER_FROM: {env['AERSOM_PAPER_FROM']}: " in out.err
    assert not paper.passed({"rows": []})  # nothing compared is not a pass ("0/0 rows agree")


def test_paper_variants_are_stripped(monkeypatch):
    from aersom_twin.experiments import paper, paper_missions
    from aersom_twin.mission.results import MissionMetrics

    submitted = []

    class Pool:
        def __init__(self, max_workers):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def submit(self, fn, name, seed):
            submitted.append((name, seed))
            summary = paper_missions.mission_summary(name, paper_missions.variant_mission(name), MissionMetrics(),
                                                     "completed", "")  # a run that computed no metric
            return type("F", (), {"result": lambda self: (name, seed, summary)})()

    monkeypatch.setattr(paper, "ProcessPoolExecutor", Pool)
    monkeypatch.delenv("AERSOM_PAPER_FROM", raising=False)
    monkeypatch.setenv("AERSOM_PAPER_SEEDS", "1")
    monkeypatch.setenv("AERSOM_PAPER_ONLY", " missions ")
    monkeypatch.setenv("AERSOM_PAPER_VARIANTS", "blade_contact, peg_in_hole ")
    rep = paper.run(seed=0)
    assert submitted == [("blade_contact", 0), ("peg_in_hole", 0)]
    assert set(rep["missions"]) == {"blade_contact", "peg_in_hole"} and rep["rows"]


def test_run_with_out_not_a_folder_is_one_line_before_the_run(tmp_path):
    from pathlib import Path

    mission = str(Path(__file__).resolve().parents[1] / "missions" / "hover_smoke.yaml")
    f = tmp_path / "a_file"
    f.write_text("keep me\n")
    for out, words in ((f, "is not a folder (it is a file)"),
                       (f / "sub", "is not a folder (a path above it is a file)")):
        r = run_cli("run", mission, "--out", str(out), "--no-progress")
        assert r.returncode == 1 and "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
        assert r.stderr.strip() == f"aersom-twin: --out {out}: {words}"
    assert f.read_text() == "keep me\n"


def test_air_is_offered_where_an_experiment_flies_and_reaches_its_run(monkeypatch, capsys):
    """``--air`` goes to the run of an experiment that takes ``aerodynamics``; elsewhere one line names
    where it works, before anything runs. Every experiment module loads (one named like the loader
    once shadowed it)."""
    import types

    from aersom_twin import cli, experiments

    modules = {name: experiments.load(name) for name in experiments.EXPERIMENTS}
    assert callable(experiments.load) and all(callable(m.run) for m in modules.values())
    assert cli.main(["experiment", "stiffness", "--air"]) == 1
    assert "has no --air (it works for: robust-flight)" in capsys.readouterr().err
    seen = {}

    def fake_run(seed=0, robot=None, aerodynamics=False):
        seen["aerodynamics"] = aerodynamics
        return {"experiment": "robust-flight", "aerodynamics": aerodynamics}

    fake = types.SimpleNamespace(run=fake_run, render=lambda r: "ok", passed=lambda r: True)
    monkeypatch.setattr(experiments, "load", lambda name: fake)
    assert cli.main(["experiment", "robust-flight", "--air", "--json"]) == 0
    assert seen == {"aerodynamics": True} and json.loads(capsys.readouterr().out)["aerodynamics"] is True
