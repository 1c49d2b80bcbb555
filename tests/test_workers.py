"""Worker processes never outlive the run: stopping the tool stops all of it."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from certify.core.workers import LocalPool, WorkerLost, fork_map


def _children(pid: int) -> set[int]:
    """Live processes whose parent is ``pid`` (from /proc)."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = open(f"/proc/{entry}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry))
    return out


def _alive(pids) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def test_fork_map_runs_closures_in_order_and_leaves_no_process():
    before = _children(os.getpid())  # other tests' helpers (a browser driver) may be running
    offset = 7  # a closure: inherited through fork, never pickled
    done = []
    assert fork_map(lambda i: i * i + offset, 9, 2, lambda i, v: done.append(i)) == [i * i + offset for i in range(9)]
    assert sorted(done) == list(range(9))
    assert not _children(os.getpid()) - before


def test_fork_map_reraises_a_task_error_and_stops_the_workers():
    def task(i):
        if i == 3:
            raise ValueError("task 3 failed")
        time.sleep(0.05)
        return i

    before = _children(os.getpid())
    with pytest.raises(ValueError, match="task 3 failed"):
        fork_map(task, 8, 2)
    time.sleep(0.2)
    assert not _children(os.getpid()) - before


def _fails_on_three(i: int) -> int:
    if i == 3:
        raise ValueError("item 3 failed")
    time.sleep(0.05)
    return i


def _kill_self_on_two(i: int) -> int:
    if i == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return i


def test_pool_map_keeps_the_order_of_the_items_over_many_maps():
    with LocalPool(3) as pool:
        for n in (0, 1, 10):
            assert list(pool.map(abs, range(-n, 0))) == [abs(i) for i in range(-n, 0)]


def test_pool_map_reraises_a_task_error_and_closes_the_pool():
    before = _children(os.getpid())
    pool = LocalPool(2)
    with pytest.raises(ValueError, match="item 3 failed"):
        pool.map(_fails_on_three, range(8))
    time.sleep(0.2)
    assert not _children(os.getpid()) - before
    with pytest.raises(ValueError, match="closed"):
        pool.map(abs, [1])


def test_pool_map_reports_a_worker_killed_from_outside():
    with LocalPool(2) as pool, pytest.raises(WorkerLost, match="item 2"):
        pool.map(_kill_self_on_two, range(6))


def _sleep_once_started(path: str) -> None:
    Path(path).touch()  # the task has started on its worker
    time.sleep(60)


def test_closing_a_pool_terminates_busy_workers(tmp_path):
    """``close`` from another thread while ``map`` waits on two tasks of a minute: both workers die at once, and
    the ``map`` returns nothing (``map`` blocks: called from the test's own thread, it returned only once the tasks
    had ended, and the workers it closed were idle). The ``map`` ends in ``WorkerLost``, or in ``OSError`` where
    ``close`` has closed the pipes before it reads them."""
    before = _children(os.getpid())
    pool = LocalPool(2)
    workers = _children(os.getpid()) - before
    started, raised = [tmp_path / "a", tmp_path / "b"], []

    def mapping():
        try:
            pool.map(_sleep_once_started, [str(p) for p in started])
        except (WorkerLost, OSError) as exc:
            raised.append(exc)

    thread = threading.Thread(target=mapping)
    thread.start()
    deadline = time.monotonic() + 60  # a wait for the tasks to start, not a budget
    while not all(p.exists() for p in started) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(workers) == 2 and all(p.exists() for p in started)
    pool.close()
    thread.join(timeout=30)
    assert not _alive(workers) and not thread.is_alive() and len(raised) == 1


@pytest.mark.parametrize(
    "sig",
    [pytest.param(s, marks=pytest.mark.slow) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGKILL)],
)
def test_killing_a_running_proof_leaves_no_worker(tmp_path, sig):
    """A long r = 3 proof on two workers; the main process gets ``sig``; a second later no worker is left (a signal
    test: its waits are on processes, wall-clock by nature)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "certify.cli",
            "check",
            "--order",
            "3",
            "--gains",
            "1,2,40",
            "--samples",
            "2000",
            "--quiet",  # killed mid-proof: its budget (the default) never ends it
        ],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        # SIGINT as from a terminal, whatever the test runner inherited (a shell's background job ignores it).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 120
        workers = set()
        while time.monotonic() < deadline and len(workers) < 2:
            workers = _children(proc.pid)
            time.sleep(0.2)
        assert len(workers) >= 2, "the proof never started its workers"
        time.sleep(1.0)  # in the middle of the proof
        proc.send_signal(sig)
        proc.wait(timeout=30)
        time.sleep(1.0)
        assert not _alive(workers), f"workers left after {sig.name}"
        err = proc.stderr.read()
        assert "Traceback" not in err, err
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("workers, pools", [(1, []), (3, [3])])
def test_check_workers_sets_how_many_processes_the_rigorous_stage_forks(workers, pools, monkeypatch, tmp_path):
    """``certify check --workers N``: one process (no pool) for 1, a pool of ``N`` forked workers otherwise."""
    import certify.rigorous.stage as stage
    from certify.cli import main

    started, real = [], stage.LocalPool

    class Recording(real):
        def __init__(self, n):
            started.append(n)
            super().__init__(n)

    monkeypatch.setattr(stage, "LocalPool", Recording)
    args = ["check", "--order", "2", "--gains", "1,2", "--samples", "2000", "--max-boxes", "20000", "--quiet"]
    assert main([*args, "--workers", str(workers), "--json", str(tmp_path / "check.json")]) == 0
    assert started == pools
