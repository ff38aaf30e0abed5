"""Issue 15: long sweeps lose nothing: checkpointed chunks, --resume, partial results on
SIGINT/SIGTERM, and Dask worker faults survived."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ntrailer as nt
import ntrailer.study.sweep
from ntrailer.cli import main
from ntrailer.study.checkpoint import CHUNKS, plan_changes, sweep_plan
from ntrailer.study.sweep import HOOKS_ENV, SweepFailed, plan_sweep, run_sweep
from sweep_faults import FAULT_ENV  # tests/, on pytest's path

GRID = "x=-1.5:1.5:5,y=-1:1:3"  # 15 runs
FLAGS = ["--grid", GRID, "--duration", "2", "--chunk", "2"]  # 8 chunks, the last of one run
CHUNK_COUNT = 8


@pytest.fixture(autouse=True)
def fault_hooks(monkeypatch):
    """Every sweep here calls tests/sweep_faults.py's observers (faults chosen by FAULT_ENV)."""
    monkeypatch.setenv(HOOKS_ENV, "sweep_faults")


def sweep(out, *extra):
    return main(["sweep", "--out", str(out), *FLAGS, "-q", *extra])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted sweep's folder."""
    out = tmp_path_factory.mktemp("ref") / "ref"
    start = time.perf_counter()
    assert sweep(out) == 0
    (out.parent / "wall_s").write_text(repr(time.perf_counter() - start))
    return out


def chunk_files(out):
    return sorted((out / CHUNKS).glob("chunk-*.npz"))


def test_an_uninterrupted_sweep_keeps_no_chunks_and_says_it_is_complete(reference):
    assert sorted(p.name for p in reference.iterdir()) == ["roa.png", "runs.csv", "summary.json"]
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["complete"] is True and summary["chunks"] == CHUNK_COUNT
    assert summary["runs"] == 15 and summary["sessions"] == 1
    # both are parts of the command's own time (the checkpoints' also before the runs
    # began: the plan and its hash), never more than it, whatever the machine's speed
    wall = float((reference.parent / "wall_s").read_text())
    assert 0 < summary["checkpoint_s"] < wall and 0 < summary["elapsed_s"] < wall


@pytest.mark.parametrize("stops", [[1], [4], [7], [2, 3]], ids=["first", "middle", "last", "twice"])
def test_interrupt_then_resume_is_byte_identical(stops, reference, tmp_path, capsys, monkeypatch):
    """SIGINT after k chunks (of 8), then --resume: runs.csv has the uninterrupted bytes."""
    out = tmp_path / "sw"
    done = 0
    for i, k in enumerate(stops):
        monkeypatch.setenv(FAULT_ENV, f"signal:INT:{k}")
        code = sweep(out, *(["--resume"] if i else []))
        err = capsys.readouterr().err
        done += k
        assert code == 130, err
        assert err.count("\n") == 1 and "interrupted (SIGINT)" in err, err
        assert f"{done} of {CHUNK_COUNT} chunks ({2 * done} of 15 runs)" in err, err
        assert "resume with: ntrailer sweep --out" in err and err.strip().endswith("--resume")
        assert len(chunk_files(out)) == done
        assert not (out / "runs.csv").exists() and not (out / "roa.png").exists()
        partial = json.loads((out / "summary.json").read_text())
        assert partial["complete"] is False and partial["stopped_by"] == "SIGINT"
        assert (partial["runs_done"], partial["chunks_done"]) == (2 * done, done)
        assert partial["sessions"] == i + 1
        # the counts so far are those of the uninterrupted sweep's first runs
        with open(reference / "runs.csv") as f:
            rows = list(csv.DictReader(f))[: 2 * done]
        assert partial["counts"]["converged"] == sum(r["converged"] == "true" for r in rows)
        assert partial["counts"]["clean"] == sum(r["clean"] == "true" for r in rows)
    monkeypatch.delenv(FAULT_ENV)
    assert sweep(out, "--resume") == 0, capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == (reference / "runs.csv").read_bytes()
    assert not (out / CHUNKS).exists()
    a = json.loads((reference / "summary.json").read_text())
    b = json.loads((out / "summary.json").read_text())
    assert b["complete"] is True and b["sessions"] == len(stops) + 1
    timing = ("elapsed_s", "vehicle_steps_per_s", "checkpoint_s", "sessions")
    assert {k: v for k, v in a.items() if k not in timing} == {
        k: v for k, v in b.items() if k not in timing
    }


def test_refusals_name_what_to_do_and_touch_nothing(tmp_path, capsys, monkeypatch):
    out = tmp_path / "sw"
    monkeypatch.setenv(FAULT_ENV, "signal:INT:3")
    assert sweep(out) == 130
    monkeypatch.delenv(FAULT_ENV)
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in chunk_files(out)}
    cases = [
        ([], "holds an unfinished sweep (3 of 8 chunks done); add --resume to continue it"),
        (["--resume", "--duration", "3"], "has another plan: duration 2 -> 3;"),
        (["--resume", "--grid", "x=-1.5:1.5:3,y=-1:1:3"], "x: 5 values in [-1.5, 1.5] -> 3"),
        (["--resume", "--chunk", "3"], "--chunk 2 -> 3 (leave --chunk out to resume)"),
        (["--resume", "--u-max", "0.5"], "u_max none -> 0.5"),
    ]
    for extra, message in cases:
        code = sweep(out, *extra)
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err, (extra, err)
    assert {p.name: p.read_bytes() for p in chunk_files(out)} == before
    # --resume with the flags (--chunk left out: the stored one) finishes it
    code = main(["sweep", "--out", str(out), *FLAGS[:4], "-q", "--resume"])
    assert code == 0 and (out / "runs.csv").exists()
    code = main(["sweep", "--out", str(out), *FLAGS[:4], "--resume"])
    assert code == 0 and "complete; nothing to resume" in capsys.readouterr().out


def test_plan_changes_name_versions_and_seeds():
    base = nt.RunConfig(duration=1.0)
    a = plan_sweep(base, samples=4, box={"x": (-1, 1)}, seed=1)
    b = plan_sweep(base, samples=4, box={"x": (-1, 1)}, seed=2)
    pa = sweep_plan(base.to_dict(), a.columns, a.rows, 2)
    assert plan_changes(pa, pa) == []
    change = plan_changes(pa, sweep_plan(base.to_dict(), b.columns, b.rows, 2))
    assert change == ["x: 4 values in [-0.711681, 0.900927] -> 4 values in [-0.816168, 0.628451]"]
    old = json.loads(json.dumps(pa))
    old["versions"]["ntrailer"] = "0.0.1"
    old["hash"] = "x"
    assert plan_changes(old, pa) == [f"ntrailer 0.0.1 -> {nt.__version__}"]
    old = json.loads(json.dumps(pa))
    old["versions"]["code"] = "0" * 16
    old["hash"] = "x"
    assert plan_changes(old, pa) == ["ntrailer's code (its source files changed)"]
    # the permutation of the same values is caught by the rows' digest
    c = plan_sweep(base, grid={"x": [1.0, 2.0], "y": [0.0, 0.5]})
    pc = sweep_plan(base.to_dict(), c.columns, c.rows, 2)
    swapped = sweep_plan(base.to_dict(), c.columns, c.rows[::-1], 2)
    assert plan_changes(pc, swapped) == ["the runs' values (the same values, in other runs)"]


def test_a_damaged_chunk_runs_again(reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "sw"
    monkeypatch.setenv(FAULT_ENV, "signal:TERM:5")
    assert sweep(out) == 143  # 128 + SIGTERM
    assert "interrupted (SIGTERM)" in capsys.readouterr().err
    monkeypatch.delenv(FAULT_ENV)
    files = chunk_files(out)
    files[1].write_bytes(files[1].read_bytes()[:100])  # truncated (a disk fault)
    assert sweep(out, "--resume") == 0
    assert (out / "runs.csv").read_bytes() == (reference / "runs.csv").read_bytes()


def test_an_interrupt_before_any_chunk_leaves_nothing(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ntrailer.study.sweep, "_run_chunk", interrupted)
    assert sweep(tmp_path / "sw") == 130
    assert capsys.readouterr().err == "ntrailer sweep: interrupted\n"
    assert list(tmp_path.iterdir()) == []


def test_a_second_interrupt_stops_at_once_and_keeps_the_chunks(tmp_path, capsys, monkeypatch):
    real = ntrailer.study.sweep._run_chunk

    def third_interrupted(base, columns, rows, threads, index=-1, engine="auto"):
        if index == 2:
            raise KeyboardInterrupt
        return real(base, columns, rows, threads, index, engine)

    monkeypatch.setattr(ntrailer.study.sweep, "_run_chunk", third_interrupted)
    assert sweep(tmp_path / "sw") == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the finished chunks are kept, resume with:" in err, err
    assert len(chunk_files(tmp_path / "sw")) == 2


def test_sigint_to_a_real_process_keeps_its_chunks(reference, tmp_path):
    """An outside SIGINT, sent once the first chunk is on disk: exit 130, then --resume."""
    out = tmp_path / "sw"
    env = {**os.environ, "PYTHONPATH": str(Path(nt.__file__).parents[1])}
    env.pop(HOOKS_ENV, None)
    code = "import sys; from ntrailer.cli import main; sys.exit(main())"
    # chunks of one run, each about 10 ms: the signal comes long before the 15th
    args = ["sweep", "--out", str(out), "--grid", GRID, "--duration", "2", "--chunk", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args], env=env, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while not chunk_files(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    line = err.strip().splitlines()[-1]
    assert "interrupted (SIGINT)" in line and line.endswith("--chunk 1 --resume"), err
    partial = json.loads((out / "summary.json").read_text())
    assert partial["complete"] is False and 1 <= partial["chunks_done"] < 15
    assert main([*args, "-q", "--resume"]) == 0
    assert (out / "runs.csv").read_bytes() == (reference / "runs.csv").read_bytes()


# --- Dask: a worker killed mid-sweep, a chunk that keeps failing ---------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            yield cluster, client


def _set_fault(client, spec):
    tests = str(Path(__file__).parent)

    def setenv(value):
        if tests not in sys.path:
            sys.path.insert(0, tests)
        os.environ[HOOKS_ENV] = "sweep_faults"
        if value is None:
            os.environ.pop(FAULT_ENV, None)
        else:
            os.environ[FAULT_ENV] = value

    client.wait_for_workers(2, timeout=60)  # a killed worker's successor too
    client.run(setenv, spec)


DASK_GRID = {"x": [-1.0, -0.5, 0.5, 1.0], "y": [-0.5, 0.5]}  # 8 runs, 4 chunks of 2


def test_a_killed_dask_worker_costs_no_row(cluster, tmp_path):
    local, client = cluster
    plan = plan_sweep(nt.RunConfig(duration=1.0), grid=DASK_GRID)
    run_sweep(plan, tmp_path / "local", chunk=2, progress=False)
    marker = tmp_path / "killed"
    _set_fault(client, f"exit:1:{marker}")  # the worker that computes chunk 1 dies, once
    try:
        summary = run_sweep(
            plan, tmp_path / "dask", chunk=2, scheduler=local.scheduler_address, progress=False
        )
    finally:
        _set_fault(client, None)
    assert marker.exists()  # the fault did happen
    assert summary["complete"] and summary["runs"] == 8
    assert (tmp_path / "dask" / "runs.csv").read_bytes() == (
        tmp_path / "local" / "runs.csv"
    ).read_bytes()


def test_a_chunk_that_keeps_failing_is_reported_with_its_runs(cluster, tmp_path):
    local, client = cluster
    plan = plan_sweep(nt.RunConfig(duration=1.0), grid=DASK_GRID)
    out = tmp_path / "dask"
    _set_fault(client, "raise:2")
    try:
        with pytest.raises(
            SweepFailed, match=r"1 chunk failed after 2 tries: chunk 2 \(runs 4-5\)"
        ):
            run_sweep(
                plan, out, chunk=2, scheduler=local.scheduler_address, progress=False, retries=1
            )
    finally:
        _set_fault(client, None)
    partial = json.loads((out / "summary.json").read_text())
    assert partial["complete"] is False and partial["runs_done"] == 6
    assert partial["failed_chunks"][0]["chunk"] == 2 and partial["failed_chunks"][0]["runs"] == [
        4,
        5,
    ]
    assert "chunk 2 fails" in partial["failed_chunks"][0]["error"]
    assert len(chunk_files(out)) == 3
    run_sweep(plan, out, scheduler=local.scheduler_address, progress=False, resume=True)
    run_sweep(plan, tmp_path / "local", chunk=2, progress=False)
    assert (out / "runs.csv").read_bytes() == (tmp_path / "local" / "runs.csv").read_bytes()


def test_an_interrupted_dask_sweep_resumes_locally(cluster, tmp_path, monkeypatch):
    """SIGINT in the client: the chunks running finish, the queued are cancelled.

    Each chunk takes 0.3 s more on the workers, so that when the first is done the two
    workers hold two and the other five wait (with chunks of a few ms, every chunk had
    sometimes finished before the signal was handled, and the sweep was complete)."""
    local, client = cluster
    grid = {"x": [-1.0, -0.5, 0.5, 1.0], "y": [-0.5, -0.25, 0.25, 0.5]}  # 8 chunks of 2
    plan = plan_sweep(nt.RunConfig(duration=1.0), grid=grid)
    out = tmp_path / "dask"
    _set_fault(client, "sleep:0.3")  # the workers'
    monkeypatch.setenv(FAULT_ENV, "signal:INT:1")  # the client's process only
    with pytest.raises(ntrailer.study.sweep.SweepInterrupted, match="interrupted \\(SIGINT\\)"):
        run_sweep(plan, out, chunk=2, scheduler=local.scheduler_address, progress=False)
    _set_fault(client, None)
    partial = json.loads((out / "summary.json").read_text())
    assert 1 <= partial["chunks_done"] < 8 and partial["scheduler"] == local.scheduler_address
    assert len(chunk_files(out)) == partial["chunks_done"]
    monkeypatch.delenv(FAULT_ENV)
    run_sweep(plan, out, progress=False, resume=True)  # on this machine, --chunk from the plan
    run_sweep(plan, tmp_path / "local", chunk=2, progress=False)
    assert (out / "runs.csv").read_bytes() == (tmp_path / "local" / "runs.csv").read_bytes()


# --- issue 27: a scheduler that accepts and never answers -----------------------------------


@pytest.fixture
def silent_scheduler():
    """A loopback server that accepts connections and never sends a byte."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    accepted = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:  # closed
                return
            accepted.append(conn)

    threading.Thread(target=serve, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}", accepted
    server.close()
    for conn in accepted:
        conn.close()


def test_a_silent_scheduler_is_refused_within_its_deadline(silent_scheduler, tmp_path, capsys,
                                                           monkeypatch):  # fmt: skip
    pytest.importorskip("distributed")
    address, accepted = silent_scheduler
    monkeypatch.setattr(ntrailer.study.sweep, "SCHEDULER_TIMEOUT", 1.0)
    monkeypatch.chdir(tmp_path)
    t0 = time.monotonic()
    code = main(
        ["sweep", "--out", "o", "--grid", "x=0", "--duration", "0.1", "--scheduler", address]
    )
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert f"--scheduler '{address}': no answer within 1 s" in err
    assert elapsed < 4.0 and len(accepted) >= 1
    assert list(tmp_path.iterdir()) == []
    # the sweep's own connection (past the address check) keeps its deadline too
    plan = plan_sweep(nt.RunConfig(duration=0.1), grid={"x": [0.0]})
    t0 = time.monotonic()
    with pytest.raises(nt.InputError, match="no answer within 1 s"):
        run_sweep(plan, tmp_path / "o", scheduler=address, progress=False)
    assert time.monotonic() - t0 < 4.0
    assert list(tmp_path.iterdir()) == []


def test_a_signal_while_connecting_stops_at_once(silent_scheduler):
    import threading

    distributed = pytest.importorskip("distributed")
    from ntrailer.errors import Interrupted
    from ntrailer.study.sweep import _connect, _Stop

    address, _ = silent_scheduler
    stop = _Stop()
    threading.Timer(0.3, lambda: setattr(stop, "signal", signal.SIGTERM)).start()
    t0 = time.monotonic()
    with pytest.raises(Interrupted, match="interrupted \\(SIGTERM\\) while connecting") as info:
        _connect(distributed, address, stop)
    assert info.value.signum == signal.SIGTERM and time.monotonic() - t0 < 1.5


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_real_process_waiting_on_a_silent_scheduler_obeys_one_signal(silent_scheduler, sig,
                                                                       code, tmp_path):  # fmt: skip
    pytest.importorskip("distributed")
    address, accepted = silent_scheduler
    env = {**os.environ, "PYTHONPATH": str(Path(nt.__file__).parents[1])}
    env.pop(HOOKS_ENV, None)
    args = ["sweep", "--out", "o", "--grid", "x=0", "--duration", "0.1", "--scheduler", address]
    # a user's terminal: SIGINT as Ctrl-C sends it, even where this test runs with it
    # ignored (a shell's background job inherits SIGINT ignored, and so would the child)
    proc = subprocess.Popen(
        [sys.executable, "-m", "ntrailer.cli", *args], cwd=tmp_path, env=env,
        stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while len(accepted) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # the address check's connection, then Dask's (which never hears)
    assert len(accepted) >= 2 and proc.poll() is None
    time.sleep(0.2)
    t0 = time.monotonic()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 3.0  # at once, not after the 10 s deadline
    assert proc.returncode == code, err
    assert err.count("\n") == 1 and "ntrailer sweep: interrupted" in err, err
    assert "Traceback" not in err and out == ""
    assert list(tmp_path.iterdir()) == []


# --- issue 27: what --resume reads is checked, before the work -----------------------------


def _interrupted_once(out, monkeypatch, capsys):
    monkeypatch.setenv(HOOKS_ENV, "sweep_faults")  # again, after a monkeypatch.undo()
    monkeypatch.setenv(FAULT_ENV, "signal:INT:2")
    assert sweep(out) == 130
    monkeypatch.delenv(FAULT_ENV)
    capsys.readouterr()


def test_resume_recomputes_the_plan_hash(tmp_path, capsys, monkeypatch):
    out = tmp_path / "sw"
    _interrupted_once(out, monkeypatch, capsys)
    plan_file = out / CHUNKS / "plan.json"
    plan = json.loads(plan_file.read_text())
    plan["base"]["duration"] = 3.0  # edited, its stored hash left as it was
    plan_file.write_text(json.dumps(plan))
    before = sorted(p.name for p in (out / CHUNKS).iterdir())
    for flags in ([], ["--duration", "3"]):  # the old flags, or the edited plan's
        t0 = time.monotonic()
        code = sweep(out, "--resume", *flags)
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1, err
        assert "its hash does not match its content" in err and time.monotonic() - t0 < 2.0
    assert sorted(p.name for p in (out / CHUNKS).iterdir()) == before  # nothing touched


def test_a_chunks_file_or_a_folder_at_a_chunk_is_found_before_the_work(tmp_path, capsys,
                                                                     monkeypatch):  # fmt: skip
    def no_work(*args, **kwargs):
        raise AssertionError("the sweep ran before refusing")

    out = tmp_path / "sw"
    out.mkdir()
    (out / CHUNKS).write_text("not a folder\n")
    monkeypatch.setattr(ntrailer.study.sweep, "_run_chunk", no_work)
    for extra in ([], ["--resume"]):
        assert sweep(out, *extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "'.chunks' is a file" in err.replace(str(out) + "/", ""), (
            err
        )
    assert sorted(p.name for p in out.iterdir()) == [CHUNKS]
    monkeypatch.undo()
    out2 = tmp_path / "sw2"
    _interrupted_once(out2, monkeypatch, capsys)
    blocker = out2 / CHUNKS / "chunk-000005.npz"
    blocker.mkdir()  # a folder where chunk 5's file goes
    monkeypatch.setattr(ntrailer.study.sweep, "_run_chunk", no_work)
    assert sweep(out2, "--resume") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "chunk-000005.npz' is not a file" in err, err
    assert blocker.is_dir() and len(chunk_files(out2)) == 3  # the two kept, and the folder
