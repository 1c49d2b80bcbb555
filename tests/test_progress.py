"""Progress on stderr: one line per finished step off a terminal, a bar with an ETA on one, nothing when disabled."""

import io

import pytest

from certify.core.progress import Progress, duration


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_off_a_terminal_each_finished_step_is_one_line_with_elapsed_time_and_eta():
    out, clock = io.StringIO(), Clock()
    with Progress("simulating", 4, stream=out, interactive=False, clock=clock) as bar:
        for k in range(4):
            clock.now += 10.0
            bar.update(k + 0.5)  # partial work draws nothing off a terminal
            bar.advance(note=f"run {k}")
    lines = out.getvalue().splitlines()
    assert lines[0] == "simulating: 1/4 (run 0), 10 s, about 30 s left"
    assert lines[2] == "simulating: 3/4 (run 2), 30 s, about 10 s left"
    assert lines[3] == "simulating: 4/4 (run 3), 40 s"  # the last step's line ends the task
    assert len(lines) == 4 and "\r" not in out.getvalue()


def test_on_a_terminal_the_bar_is_redrawn_in_place_with_its_eta():
    out, clock = io.StringIO(), Clock()
    bar = Progress("checking", 10, stream=out, interactive=True, refresh=0.5, clock=clock)
    clock.now = 2.0
    bar.update(5)
    clock.now = 2.1
    bar.update(6)  # within `refresh` of the last redraw: not drawn
    bar.close()
    text = out.getvalue()
    assert text.count("\r") == 2 and "\n" not in text.split("done in")[0]
    assert "[############------------]  50% ETA 2.0 s" in text
    assert text.endswith("checking: done in 2.1 s\n")


def test_disabled_progress_prints_nothing():
    out = io.StringIO()
    with Progress("x", 3, enabled=False, stream=out, interactive=False) as bar:
        bar.advance(note="a")
        bar.update(2)
    assert out.getvalue() == ""


def test_a_bound_on_the_work_gives_no_eta_and_a_transient_bar_leaves_no_line():
    out, clock = io.StringIO(), Clock()
    with Progress("rounds", 25, stream=out, interactive=False, estimate=False, clock=clock) as bar:
        clock.now = 3.0
        bar.advance(note="round 1")
    assert out.getvalue().splitlines()[0] == "rounds: 1/25 (round 1), 3.0 s"
    out = io.StringIO()
    with Progress("simulating", 100, stream=out, interactive=True, summary=False) as bar:
        bar.update(50)
    assert not out.getvalue().endswith("\n") and out.getvalue().endswith("\r\033[K")


def test_durations_read_as_seconds_then_minutes():
    assert [duration(s) for s in (3.21, 42.4, 125)] == ["3.2 s", "42 s", "2 min 05 s"]
    with pytest.raises(ValueError, match="`total`"):
        Progress("x", 0)


@pytest.mark.parametrize("flag, shown", [("--verbose", True), ("--quiet", False)])
def test_check_verbose_prints_the_synthesis_rounds_and_quiet_does_not(flag, shown, capfd, tmp_path):
    """A synthesis takes seconds to minutes: ``certify check --verbose`` shows each cutting-plane round."""
    from certify.cli import main

    args = ["check", "--order", "2", "--gains", "1,2", "--lyapunov", "synthesised", "--family", "energies"]
    args += ["--no-rigorous", "--samples", "2000", "--synthesis-fresh", "2000", flag]
    capfd.readouterr()
    assert main([*args, "--json", str(tmp_path / "check.json")]) == 0
    err = capfd.readouterr().err
    assert ("synthesising V1" in err and "round 1:" in err) is shown, err
