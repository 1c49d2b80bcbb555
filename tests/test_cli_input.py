"""Bad input on the command line exits 1 with one line on stderr naming the option or file, writes
nothing and never shows a traceback; valid input runs; the main job exits 0 once its report is written.

The property-based test drives :func:`certify.cli.main` with generated argument lists: every option of
every command (and ``--config`` files), valid values with tiny budgets and values outside the domain
documented by ``--help``. Each option's domain is read from the parser, the table its ``--help`` prints and its
parsing checks (:func:`domain`), so the generated lines cannot go stale (a ``tune --seed`` of 2**40 was once
drawn as valid, after the tool had rightly bounded it below 2**32).
"""

from __future__ import annotations

import contextlib
import json
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from budgets import CEILING
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from certify.cli import main
from certify.cli_parser import build_parser
from certify.rigorous.stage import NONNEGATIVE_CLAIMS

TMP = "@TMP@"  # the example's own folder, substituted when it runs

# Domains: (low, low_open, high, high_open, integer); those of options come from the parser (domain).
POSITIVE = (0.0, True, None, False, False)
NONNEGATIVE = (0.0, False, None, False, False)
REAL = (None, False, None, False, False)
_SUBCOMMANDS = next(a for a in build_parser()._actions if a.dest == "command").choices


def domain(command: str, option: str) -> tuple:
    """The domain of ``command``'s ``option`` (of each entry of a list), as its parser checks it and its
    ``--help`` prints it."""
    action = next(a for a in _SUBCOMMANDS[command]._actions if option in a.option_strings)
    d = action.type.domain
    return (d.low, d.low_open, d.high, d.high_open, d.integer)


ORDER = domain("check", "--order")


def _text(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


def outside(domain) -> st.SearchStrategy[str]:
    """Strings that are no value of ``domain``: not numbers, not finite, below or above it, not integral."""
    low, low_open, high, high_open, integer = domain
    parts = []  # numbers out of range first: hypothesis favours the first branches
    if low is not None:
        below = st.floats(-1e300, low, exclude_max=not low_open, allow_nan=False)
        parts.append(below.filter(lambda x: x < low or (low_open and x == low)).map(_text))
    if high is not None:
        above = st.floats(high, 1e300, exclude_min=not high_open, allow_nan=False)
        parts.append(above.filter(lambda x: x > high or (high_open and x == high)).map(_text))
    if integer:
        parts.append(st.floats(min_value=max(low, 0) + 0.01, max_value=1e6).filter(lambda x: x != int(x)).map(repr))
    return st.one_of(*parts, st.sampled_from(["nan", "-nan", "inf", "-inf", "1e999", "x", "", "1,2", "0x10"]))


def inside(lo: float, hi: float, integer: bool = False) -> st.SearchStrategy[str]:
    if integer:
        return st.integers(int(lo), int(hi)).map(str)
    return st.floats(lo, hi, allow_nan=False).map(_text)


def within(dom, lo: float, hi: float) -> st.SearchStrategy[str]:
    """Values of ``dom`` in ``[lo, hi]`` (the test's small budgets), ``hi`` cut at the domain's own end."""
    low, low_open, high, high_open, integer = dom
    if high is not None:
        hi = min(hi, high - (1 if integer else 0) if high_open else high)
    return inside(lo, hi, integer)


def gains_list(n: int, lo: float = 0.5, hi: float = 4.0) -> st.SearchStrategy[str]:
    return st.lists(st.floats(lo, hi), min_size=n, max_size=n).map(lambda v: ",".join(map(_text, v)))


def bad_list(n: int, entry_domain=POSITIVE) -> st.SearchStrategy[str]:
    """A list of ``n`` entries with one outside ``entry_domain``, or of the wrong length."""
    good = st.floats(0.5, 4.0).map(_text)
    one_bad = st.tuples(st.lists(good, min_size=n, max_size=n), st.integers(0, n - 1), outside(entry_domain))
    wrong = st.sampled_from([n + 1, max(n - 1, 1) if n > 1 else n + 2]).flatmap(lambda m: gains_list(m))
    spliced = one_bad.map(lambda t: ",".join(t[0][: t[1]] + [t[2]] + t[0][t[1] + 1 :]))
    return st.one_of(spliced, wrong)


@dataclass
class Case:
    """One generated command line, and what it must do."""

    command: str
    options: list = field(default_factory=list)  # (option, value or None for a flag)
    bad: set = field(default_factory=set)  # an exit-1 message must name one of these
    maybe: set = field(default_factory=set)  # valid values that may still be refused, naming one of these
    files: dict = field(default_factory=dict)  # inputs to create: name -> bytes
    outputs: list = field(default_factory=list)  # files a run that exits 0 or 2 writes
    positional: list = field(default_factory=list)
    config: str | None = None  # TOML text, "missing" for a missing file
    in_config: set = field(default_factory=set)
    omit_command: bool = False
    equals: set = field(default_factory=set)  # options written --opt=value

    def set(self, option: str, value: str | None) -> None:
        """``option`` once, with ``value`` (a later occurrence would override it on the line only)."""
        self.options = [(o, v) for o, v in self.options if o != option] + [(option, value)]

    def argv(self, folder: Path) -> list[str]:
        line = []
        for option, value in self.options:
            if option in self.in_config:
                continue
            if value is None:
                line.append(option)
            elif option in self.equals:
                line.append(f"{option}={value}")
            else:
                line += [option, value]
        line = [a.replace(TMP, str(folder)) for a in line + self.positional]
        head = [] if self.omit_command else [self.command]
        if self.config is not None:
            name = "missing.toml" if self.config == "missing" else "run.toml"
            return ["--config", str(folder / name), *head, *line]
        return head + line


class Builder:
    """Draws each option valid, or (while bad values are wanted) sometimes outside its domain."""

    def __init__(self, draw, command: str):
        self.draw, self.case = draw, Case(command)
        self.want_bad = self.chance(BAD_SHARE[command])
        self.invalid = {}  # option -> its out-of-domain strategy, for options drawn valid

    def spoil_one(self) -> None:
        """Where bad input is wanted and none was drawn: one option, picked at random, made bad."""
        if self.want_bad and not self.case.bad and self.invalid:
            option = self.pick(sorted(self.invalid))
            self.case.set(option, self.draw(self.invalid[option]))
            self.case.bad.add(option)

    def uniform(self) -> float:
        """About uniform on [0, 1): hypothesis favours small integers, which a fixed permutation of
        0..999 spreads over the range (its own draws would make every first choice the usual one)."""
        return (self.draw(st.integers(0, 999)) * 389 + 117) % 1000 / 1000

    def chance(self, p: float) -> bool:
        return self.uniform() < p

    def pick(self, items: list):
        return items[int(self.uniform() * len(items))]

    def value(self, option: str, valid, invalid, *, always: bool = False, p: float = 0.3) -> str | None:
        if not always and not self.chance(p):
            return None
        if self.want_bad and self.chance(0.05):
            value = self.draw(invalid)
            self.case.bad.add(option)
        else:
            value = self.draw(valid)
            self.invalid[option] = invalid
        self.case.options.append((option, value))
        if self.chance(0.2):
            self.case.equals.add(option)
        return value

    def number(self, option, lo, hi, **kw):
        """``option`` drawn in ``[lo, hi]`` within its domain (:func:`domain`), or outside that domain."""
        dom = domain(self.case.command, option)
        return self.value(option, within(dom, lo, hi), outside(dom), **kw)

    def flag(self, option: str, p: float = 0.3) -> bool:
        if self.chance(p):
            self.case.options.append((option, None))
            return True
        return False

    def choice(self, option, choices, p=0.3):
        return self.value(option, st.sampled_from(choices), st.sampled_from(["bogus", "", "HONG"]), p=p)

    def output(self, option: str, name: str, p: float = 0.3) -> None:
        invalid = st.just(f"{TMP}/no-such-folder/{name}")
        if self.value(option, st.just(f"{TMP}/{name}"), invalid, p=p) == f"{TMP}/{name}":
            self.case.outputs.append(name)

    def engine(self) -> None:
        """``--dask`` only with an address of no cluster (a valid one starts a cluster: seconds)."""
        if self.want_bad and self.chance(0.05):
            bad = st.sampled_from(["", "local:0", "local:-2", "local:x", "tcp://h", "tcp://h:0", "udp://h:1", "h:1"])
            self.case.options.append(("--dask", self.draw(bad)))
            self.case.bad.add("--dask")

    def verbosity(self) -> None:
        quiet = self.flag("--quiet", 0.4)
        if (self.want_bad or not quiet) and self.flag("--verbose", 0.15) and quiet:
            self.case.bad |= {"--quiet", "--verbose"}

    def plant(self, fixed: bool = False) -> None:
        """The plant bounds; ``fixed``: only the paper's (simulate), any other value is bad."""
        paper = {"--gamma-min": 2.5, "--gamma-max": 3.5, "--gamma-dot-max": 0.25, "--phi-dot-max": 1, "--phi-max": 1}
        ranges = {"--gamma-min": (0.5, 2.5), "--gamma-max": (3.0, 5.0)}
        for option, default in paper.items():
            crossed = {"--gamma-min": st.just("10"), "--gamma-max": st.just("0.1")}.get(option, st.nothing())
            invalid = st.one_of(outside(domain(self.case.command, option)), crossed)
            if fixed:
                valid, invalid = st.just(_text(default)), st.one_of(invalid, inside(0.01, 2.4))
            else:
                valid = inside(*ranges.get(option, (0.0, 2.0)))
            self.value(option, valid, invalid, p=0.15)

    def lyapunov(self) -> None:
        if self.choice("--lyapunov", ["hong", "synthesised"], p=0.15) == "synthesised":
            self.number("--synthesis-fresh", 1, 200, always=True)
        else:
            self.number("--synthesis-fresh", 1, 10**6, p=0.1)
        self.number("--synthesis-bound", 1, 1e4, p=0.15)

    def order_and_gains(self, orders=(1, 2), required: bool = True) -> int:
        """``--order`` and ``--gains`` of one length; a bad order, list or a missing required option."""
        case, draw = self.case, self.draw
        r = self.pick(orders)
        mode = self.pick(["ok"] * 5 + ["order", "gains", "missing"]) if self.want_bad else "ok"
        if mode == "missing" and required:
            case.bad |= {"--order", "--gains"}
            if self.chance(0.5):
                case.options.append(("--order", str(r)))
            return r
        case.options.append(("--order", draw(outside(ORDER)) if mode == "order" else str(r)))
        bad = bad_list(r, domain(case.command, "--gains"))
        case.options.append(("--gains", draw(bad) if mode == "gains" else draw(gains_list(r))))
        case.bad |= {"order": {"--order"}, "gains": {"--gains"}}.get(mode, set())
        return r


def _check(b: Builder) -> None:
    b.order_and_gains()
    b.choice("--controller", ["hong", "modified-hong", "modified-hong-v"])
    b.number("--kp", 1, 3)
    b.number("--ki", 0.1, 3)
    b.plant()
    b.number("--decay-fraction", 0.05, 0.95, p=0.15)
    b.number("--samples", 100, 300, always=True)
    b.number("--seed", 0, 2**40, p=0.2)
    b.number("--reset-period", 0.1, 5, p=0.15)
    b.output("--json", "out.json")
    b.lyapunov()
    rigorous = not b.flag("--no-rigorous", 0.5)
    b.number("--gap", 0.05, 0.5, p=0.15)
    b.number("--time-budget", 0.05, 0.3, p=0.15)  # a value to parse: the box count below bounds the proofs
    b.number("--max-boxes", 1, 300, always=rigorous, p=0.15)
    if (rigorous or b.want_bad) and b.chance(0.25):
        names = [b.pick(["c", "A", "d", "phi_star", "v1"]) for _ in range(b.pick([1, 2, 3]))]
        names = names if b.want_bad else list(dict.fromkeys(names))
        for name in names:
            dom = NONNEGATIVE if name in NONNEGATIVE_CLAIMS else POSITIVE  # the rule of cli_arguments.claim
            b.value("--claim", within(dom, 0.001, 10), outside(dom), always=True)
            option, value = b.case.options.pop()  # the value, written NAME=VALUE
            b.case.options.append((option, f"{name}={value}"))
        if len(set(names)) < len(names) or not rigorous:
            b.case.bad.add("--claim")
    if (rigorous or b.want_bad) and b.chance(0.15):
        b.case.options.append(("--certificate", f"{TMP}/cert.json"))
        b.case.outputs.append("cert.json")
        if not rigorous:
            b.case.bad.add("--certificate")
    if (rigorous or b.want_bad) and b.chance(0.1):
        b.case.options.append(("--checkpoint", f"{TMP}/run.npz"))
        b.case.outputs.append("run.npz")
        if not rigorous:
            b.case.bad.add("--checkpoint")
    if b.want_bad and b.chance(0.05):  # no checkpoint there: bad input naming the option
        b.case.options.append(("--resume", f"{TMP}/missing.npz"))
        b.case.bad.add("--resume")


def _tune(b: Builder) -> None:
    r = 1
    if b.want_bad and b.chance(0.3):
        b.case.options.append(("--order", b.draw(outside(ORDER))))
        b.case.bad.add("--order")
    else:
        b.case.options.append(("--order", "1"))
    b.choice("--controller", ["hong", "modified-hong", "modified-hong-v"])
    b.plant()
    if b.choice("--objective", ["lambda0", "settling", "control"]) in ("settling", "control"):
        b.case.options.append(("--z0", "1"))
    b.number("--time-budget", 0.3, 1.5, p=0.2)  # a value to parse: the counts below bound the search
    b.value("--start", gains_list(r, 0.5, 3), bad_list(r, domain("tune", "--start")), p=0.2)
    gain = domain("tune", "--max-gain")
    b.value("--max-gain", within(gain, 10, 1e9), st.one_of(outside(gain), st.just("0.25")), p=0.2)
    b.number("--samples", 100, 200, always=True)
    b.number("--final-samples", 100, 300, always=True)
    b.number("--generations", 1, 2, always=True)
    b.number("--population", 2, 3, always=True)
    b.case.options.append(("--workers", "1"))  # a pool's start-up would dominate these sub-second budgets
    b.number("--proofs", 1, 1, always=True)
    b.number("--seed", 0, 2**40, p=0.2)
    b.case.options.append(("--no-rigorous", None))
    b.output("--json", "tuning.json")
    b.choice("--families", ["hong", "synthesised", "both"], p=0.2)
    b.number("--synthesis-fresh", 1, 200, always=True)
    b.number("--synthesis-bound", 1, 1e4, p=0.15)


def _simulate(b: Builder) -> None:
    case = b.case
    scenario = b.choice("--scenario", ["pure", "host", "theorem2", "theorem3", "prop1", "paper"], p=0.8)
    r = b.pick([4, 4, 1, 2])
    if r != 4 or b.chance(0.5):
        case.options.append(("--order", str(r)))
    given_gains = r != 4 or b.chance(0.5)
    if given_gains:
        b.value("--gains", gains_list(r), bad_list(r), always=True)
    elif b.want_bad and b.chance(0.2):  # no gains for an order other than 4
        case.set("--order", "2")
        case.bad.add("--gains")
    if r != 4 or b.chance(0.5):
        b.value("--z0", gains_list(r, -5, 5), bad_list(r, REAL), always=True)
    b.choice("--controller", ["hong", "modified-hong", "modified-hong-v"])
    b.number("--kp", 1, 3)
    b.number("--ki", 0.1, 3)
    b.plant(fixed=True)
    b.number("--lambda", 0.5, 5)
    b.number("--step", 0.005, 0.05, always=True)
    b.number("--horizon", 0.01, 0.2, always=True)
    b.number("--batch", 0, 3)
    b.number("--seed", 0, 2**40, p=0.15)
    b.number("--tolerance", 1e-4, 1)
    if b.flag("--certificate", 0.1):
        case.maybe.add("--certificate")  # refused where Theorem 1 does not apply to the tuning
    b.output("--json", "runs.json")
    if (scenario in (None, "paper") or b.want_bad) and b.chance(0.04):  # figures: seconds
        case.options.append(("--out", f"{TMP}/runs"))
        if scenario in (None, "paper"):
            case.outputs.append("runs")
        else:
            case.bad.add("--out")


def _paper(b: Builder) -> None:
    b.output("--out", "report", p=0.9)
    # Every budget is given: with one left at its default, an example is the whole main job (minutes). They are
    # values to parse (a `paper` line here is always bad input, refused before it runs: BAD_SHARE).
    b.number("--samples", 100, 300, always=True)
    b.number("--time-budget", 0.1, 1, always=True)
    b.number("--tuning-budget", 0.1, 1, always=True)
    b.number("--r4-budget", 0.1, 1, always=True)
    b.number("--horizon", 0.01, 0.2, always=True)
    b.number("--step", 0.005, 0.05, always=True)
    b.number("--batch", 0, 3, always=True)
    b.flag("--strict")
    b.case.omit_command = b.chance(0.3)


CERTIFICATES = {  # kind -> exit 1 (bad input) or the code of a file that reads
    "missing": 1,
    "folder": 1,
    "list": 1,
    "not json": 1,
    "not utf-8": 1,
    "no claims": 1,
    "future format": 2,
    "tampered": 2,
    "genuine": 0,
}


def _recheck(b: Builder) -> None:
    kind = b.pick(sorted(CERTIFICATES))
    b.case.positional.append(f"{TMP}/cert-{kind.replace(' ', '-')}.json")
    b.case.files["certificate"] = kind
    if CERTIFICATES[kind] == 1:
        b.case.bad.add(f"cert-{kind.replace(' ', '-')}.json")


BUILDERS = dict(check=_check, tune=_tune, simulate=_simulate, paper=_paper, recheck=_recheck)
BAD_SHARE = dict(check=0.5, simulate=0.5, recheck=0.0, tune=0.85, paper=1.0)  # a valid `paper` takes minutes


def _toml(option: str, value) -> str:
    key = option[2:] if option != "--claim" else "claim"
    if value is None:
        return f"{key} = true"
    return f"{key} = {json.dumps(value)}"


def _config(b: Builder) -> None:
    """Move some options into a ``--config`` file, or make the file itself bad."""
    case = b.case
    case.in_config = {o for o, _ in case.options if o not in ("--claim", "--bogus") and b.chance(0.5)}
    lines = [_toml(o, v) for o, v in case.options if o in case.in_config]
    trouble = b.pick([None] * 6 + ["unknown", "toml", "missing", "bool", "flag"])
    lines += {"unknown": ["bogus = 1"], "toml": ["order = "], "bool": ["seed = true"], "flag": ["quiet = 3"]}.get(
        trouble, []
    )
    case.config = "missing" if trouble == "missing" else "\n".join(lines) + "\n"
    if trouble is not None:
        case.bad.add("--config")


@st.composite
def command_lines(draw, command: str) -> Case:
    b = Builder(draw, command)
    BUILDERS[command](b)
    if command != "recheck":
        b.engine()
    b.verbosity()
    if b.want_bad and b.chance(0.05):
        b.case.options.append(("--bogus", "1"))
        b.case.bad.add("--bogus")
    b.invalid.pop("--claim", None)  # repeated, and written NAME=VALUE
    b.spoil_one()
    if command != "recheck" and b.chance(0.2):
        _config(b)
    return b.case


@pytest.fixture(scope="module")
def genuine_certificate(tmp_path_factory) -> Path:
    """A certificate of r = 1 Hong (every claim proved in at most 192 boxes; on the numpy kernel, which proves
    these in 2 s of CPU where the compiled kernels spend about a minute compiling theirs)."""
    path = tmp_path_factory.mktemp("cert") / "cert.json"
    args = ["check", "--order", "1", "--gains", "1", "--samples", "200", "--quiet", "--kernel", "numpy"]
    args += ["--max-boxes", "10000", "--time-budget", str(CEILING)]
    assert main([*args, "--certificate", str(path)]) == 0
    return path


def _tampered(certificate: bytes) -> bytes:
    """The certificate with one leaf fewer than its tree has."""
    data = json.loads(certificate)
    data["claims"][0]["charts"][0]["leaves"] += 1
    return json.dumps(data).encode()


FILES = {
    "list": b"[1, 2]",
    "not json": b"not json",
    "not utf-8": b'\xff\xfe{"format": 1}',
    "no claims": b'{"format": 1}',
    "future format": b'{"format": 99, "claims": []}',
}


def _certificate_file(path: Path, kind: str, genuine: Path) -> None:
    if kind == "folder":
        path.mkdir()
    elif kind == "tampered":
        path.write_bytes(_tampered(genuine.read_bytes()))
    elif kind == "genuine":
        path.write_bytes(genuine.read_bytes())
    elif kind != "missing":
        path.write_bytes(FILES[kind])


def _listing(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


def _run(case: Case, capfd, genuine: Path):
    with tempfile.TemporaryDirectory() as name, contextlib.chdir(name):
        folder = Path(name)
        if case.config not in (None, "missing"):
            (folder / "run.toml").write_text(case.config.replace(TMP, str(folder)))
        if "certificate" in case.files:
            _certificate_file(Path(case.positional[0].replace(TMP, name)), case.files["certificate"], genuine)
        before = _listing(folder)
        capfd.readouterr()
        code = main(case.argv(folder))
        out, err = capfd.readouterr()
        written = _listing(folder) - before
    return code, out, err, before, written


def _names_one_of(message: str, names: set[str]) -> bool:
    return any(re.search(rf"(?<![\w-]){re.escape(n)}(?![\w-])", message) for n in names)


def _check_run(case: Case, capfd, genuine: Path) -> None:
    code, out, err, before, written = _run(case, capfd, genuine)
    event(f"{case.command}: exit {code}{'' if case.config is None else ', --config'}")
    assert code in (0, 1, 2)
    assert "Traceback" not in err and "Traceback" not in out
    if code == 1:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert _names_one_of(lines[0], case.bad or case.maybe), (lines[0], case.bad or case.maybe)
        assert not written, written
    if case.bad:
        assert code == 1, (code, case.bad, err[-500:])
    elif code == 1:
        assert case.maybe, err
    else:
        expected = set(case.outputs)
        if "run.npz" in expected and "`--checkpoint`: nothing written" in err:  # no V1 to prove: no search to save
            expected.discard("run.npz")
        assert expected <= written, (case.outputs, written)
    if case.command == "recheck" and not case.bad:
        assert code == CERTIFICATES[case.files["certificate"]], out


EXAMPLES = dict(check=60, simulate=50, tune=20, recheck=30, paper=40)  # 15-60 s in all on 2 shared cores


@pytest.mark.parametrize(
    "command",
    [pytest.param(c, marks=pytest.mark.slow) if c in ("check", "recheck", "tune") else c for c in sorted(EXAMPLES)],
)  # tune: its searches take seconds each
def test_generated_command_lines_exit_cleanly_and_bad_input_names_its_option(command, capfd, genuine_certificate):
    """Every run exits 0, 1 or 2 without a traceback; a bad value exits 1 with one line on stderr naming
    its option (or file) and writes nothing; valid values are accepted (refused only where an option is
    inapplicable to the tuning, naming it), and a run that is not refused writes the outputs it was given."""

    @settings(
        max_examples=EXAMPLES[command],
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
        phases=[Phase.explicit, Phase.reuse, Phase.generate],  # no shrinking: a valid run takes seconds
    )
    @given(case=command_lines(command))
    def run(case):
        _check_run(case, capfd, genuine_certificate)

    run()


@pytest.mark.parametrize("command", sorted(EXAMPLES))
def test_every_numeric_options_domain_is_the_one_its_help_prints(command):
    """The domains the generated lines draw from (:func:`domain`) are those ``--help`` documents (for a single
    number; a list's help words its entries' domain in the plural)."""
    parser = _SUBCOMMANDS[command]
    help_text = " ".join(parser.format_help().split())
    for action in parser._actions:
        d = getattr(action.type, "domain", None)
        if d is not None and action.help and not getattr(action.type, "entries", False):
            assert str(d) in " ".join(action.help.split()) or str(d) in help_text, (command, action.option_strings)
    if command == "tune":  # the stale entry: a seed of 2**32 or more is refused (numpy's RandomState)
        assert domain("tune", "--seed")[2] == 2**32 - 1
