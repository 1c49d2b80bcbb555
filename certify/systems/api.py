"""``certify_system``: a user's homogeneous loop through the stages (docs/systems.md, docs/theory.md §10).

1. the checks: homogeneity term by term (50 digits), ``V`` continuous, the right-hand side's discontinuities
   and where ``V`` may not be ``C^1`` (:mod:`.checks`);
2. with a basis, the synthesis of ``V`` by linear programming, or a Farkas certificate that the basis cannot
   give one (:mod:`.synthesis`);
3. ``V > 0`` on the sphere, sampled then proved, its certified minimum then a floor of ``V``;
4. ``Vdot <= -c V^(1 + degree/m)`` on the sphere for every perturbation and Filippov selection, ``c`` the
   certified minimum of ``-Vdot / V^(1 + degree/m)`` (or a claimed ``c``), sampled then proved;
5. the certificate of what was proved, when asked.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

from certify.core.outputs import SystemOutput
from certify.core.workers import LocalPool
from certify.rigorous.optimise import SignClaim
from controllers.validation import InvalidParameterError

from .certificate import certificate_data
from .checks import Finding, check_system
from .checks import findings as findings_of
from .guided import cut_points, findings
from .objectives import SystemObjective
from .proofs import ProofOptions, Statement, prove_statement
from .synthesis import LOOP_KEYS, SynthesisResult, synthesis_loop, synthesise_lyapunov
from .system import System, system_to_data
from .text import readable

__all__ = ["SystemResult", "certify_system"]


@dataclass(frozen=True)
class SystemResult:
    """What :func:`certify_system` found: the system (with its synthesised ``V``), the statements ``V > 0`` and
    the decay, the smoothness findings, the synthesis record, the certificate data (when asked), and the guided
    rounds (``None`` unless asked: round 0 the first ``V``, then each round's cuts, rows and outcomes)."""

    system: System
    positivity: Statement | None
    decay: Statement | None
    findings: tuple[Finding, ...]
    synthesis: SynthesisResult | None = None
    certificate: dict | None = field(default=None, repr=False)
    seconds: float = 0.0
    guided: list | None = field(default=None, repr=False)

    @property
    def certified(self) -> bool:
        """``V > 0`` and the decay inequality both certified."""
        return all(s is not None and s.status == "certified" for s in (self.positivity, self.decay))

    @property
    def c(self) -> float | None:
        """The certified ``c`` of ``Vdot <= -c V^(1 + degree/m)`` (``None`` unless certified)."""
        return self.decay.lower if self.decay is not None and self.decay.status == "certified" else None

    def _synthesis(self) -> dict | None:
        if self.synthesis is None:
            return None
        out = self.synthesis.to_dict()
        return out if self.guided is None else dict(out, guided=self.guided)

    def to_dict(self) -> dict:
        """The JSON of ``certify system --json`` (:class:`certify.core.outputs.SystemOutput`)."""
        s = self.system
        return SystemOutput(
            system=system_to_data(s),
            lyapunov=None if s.lyapunov is None else readable(s.lyapunov),
            decay_exponent=str(s.decay_exponent),
            certified=self.certified,
            statements=tuple(x.to_dict() for x in (self.positivity, self.decay) if x is not None),
            findings=tuple(dict(f.__dict__, exponent=str(f.exponent), sentence=f.sentence()) for f in self.findings),
            synthesis=self._synthesis(),
            seconds=self.seconds,
        ).to_dict()


def _texts(system: System) -> tuple[str, str]:
    a = system.decay_exponent
    power = "" if a == 1 else f"^({a})"
    return "V > 0", f"Vdot <= -c V{power}"


def _statements(system: System, options: ProofOptions, claim_c: float | None, executor_map):
    """``(positivity, decay, items of the certificate)``."""
    positive_text, decay_text = _texts(system)
    positive = SystemObjective(system, "V")
    positivity, m_pos = prove_statement(
        positive, positive_text, SignClaim(0.0, strict=True), options=options, executor_map=executor_map
    )
    items = []
    if positivity.status not in ("certified", "sampled"):
        return positivity, None, items
    floor = positivity.lower if positivity.lower is not None and positivity.lower > 0 else 0.0
    objective = SystemObjective(system, "decay", floor=floor if options.rigorous else 0.0)
    claim = SignClaim(0.0, strict=True) if claim_c is None else SignClaim(float(claim_c), strict=False)
    decay, m_dec = prove_statement(objective, decay_text, claim, options=options, executor_map=executor_map)
    if options.keep and m_pos is not None:
        items.append((SystemObjective(system, "V"), m_pos, False))
        if m_dec is not None and decay.status == "certified":
            items.append((objective, m_dec, False))
    return positivity, decay, items


def _proved(system: System, options: ProofOptions, claim_c: float | None) -> tuple:
    """``(positivity, decay, certificate items)`` of ``system``'s ``V``, in a pool of ``options.workers``."""
    pool = LocalPool(options.workers) if options.workers > 1 and options.rigorous else None
    try:
        return _statements(system, options, claim_c, pool.map if pool else map)
    finally:
        if pool is not None:
            pool.close()


def _round(k: int, synthesis: SynthesisResult, proved: tuple, *, cuts=(), rows=(0, 0), same=False) -> dict:
    """One guided round's record: the cuts (the prover's points), the rows they gave, the synthesis's outcome
    (``same``: the cuts left ``theta`` as it was, and the ``V`` was not proved again) and each statement's."""
    statements = []
    for s in proved[:2]:
        if s is not None:
            at = s.point if s.status == "refuted" else (s.worst or {}).get("at")
            statements.append(
                dict(
                    kind=s.kind,
                    status=s.status,
                    lower=s.lower,
                    best=s.best,
                    sampled=s.sampled["value"],
                    boxes=s.boxes,
                    point=at,
                )
            )
    keys = ("status", "rounds", "constraints", "rate", "message")
    return dict(
        round=k,
        cuts=list(cuts),
        rows=dict(flow=rows[0], positivity=rows[1]),
        synthesis={key: getattr(synthesis, key) for key in keys} | dict(unchanged=same),
        lyapunov=None if synthesis.lyapunov is None else readable(synthesis.lyapunov),
        statements=statements,
    )


def _synthesised(system: System, options: ProofOptions, claim_c: float | None, settings: dict) -> tuple:
    """Synthesise ``V`` and prove it, then the guided rounds (:mod:`.guided`, docs/theory.md §10.5): while a
    statement is refuted or not closed, the prover's points become rows of the same cutting-plane loop, ``V``
    is synthesised again and proved again, at most ``guided_rounds`` times. ``(system with V, synthesis,
    statements, rounds)``; ``rounds`` is ``None`` with ``guided_rounds`` 0."""
    guided = settings.pop("guided_rounds", 0)
    loop = synthesis_loop(system, **{k: settings.pop(k) for k in LOOP_KEYS if k in settings})
    synthesis = synthesise_lyapunov(system, loop=loop, **settings)
    proved, candidate = (None, None, []), system
    if synthesis.lyapunov is not None:
        candidate = system.with_lyapunov(synthesis.lyapunov)
        proved = _proved(candidate, options, claim_c)
    rounds = [_round(0, synthesis, proved)] if guided else None
    while rounds is not None and len(rounds) <= guided and synthesis.lyapunov is not None:
        cuts = findings(*proved[:2])
        flow, positivity = cut_points(loop, cuts, synthesis.theta, synthesis.rate)
        if not (len(flow) or len(positivity)):
            break  # both statements certified, or the prover left no point to cut at
        added = loop.add(flow, positivity)
        previous, synthesis = synthesis, synthesise_lyapunov(system, loop=loop, **settings)
        same = synthesis.theta == previous.theta
        if synthesis.lyapunov is None:
            proved, candidate = (None, None, []), system
        elif not same:
            candidate = system.with_lyapunov(synthesis.lyapunov)
            proved = _proved(candidate, options, claim_c)
        rounds.append(_round(len(rounds), synthesis, proved, cuts=cuts, rows=added, same=same))
        if same:
            break  # another round would prove the same V
    return candidate, synthesis, proved, rounds


def certify_system(
    system: System,
    options: ProofOptions = ProofOptions(),
    *,
    claim_c: float | None = None,
    synthesis_options: dict | None = None,
) -> SystemResult:
    """Check, synthesise if asked, sample and prove ``system`` (module docstring). ``claim_c``: prove
    ``Vdot <= -claim_c V^(1 + degree/m)`` (default: ``c > 0``, with ``c`` the certified minimum);
    ``synthesis_options``: keyword arguments of :func:`~certify.systems.synthesis.synthesise_lyapunov`, and
    ``guided_rounds`` (default 0). The settings the system carries (its ``synthesis``, docs/systems.md) apply
    where these and ``options.seed`` give none."""
    clock = time.perf_counter()
    if not isinstance(system, System):
        raise InvalidParameterError(f"`system` must be a certify.systems.System, got {type(system).__name__}")
    carried = dict(system.synthesis)
    if options.seed is None:
        options = replace(options, seed=system.seed)
    check_system(system, seed=options.seed)
    synthesis, rounds = None, None
    if system.lyapunov is None:
        settings = carried | dict(seed=options.seed, progress=options.progress) | dict(synthesis_options or {})
        system, synthesis, proved, rounds = _synthesised(system, options, claim_c, settings)
        if synthesis.lyapunov is None and rounds is None:
            seconds = time.perf_counter() - clock
            return SystemResult(system, None, None, tuple(findings_of(system)), synthesis=synthesis, seconds=seconds)
    else:
        proved = _proved(system, options, claim_c)
    positivity, decay, items = proved
    certificate = certificate_data(items) if options.keep and items else None
    found = tuple(findings_of(system))
    seconds = time.perf_counter() - clock
    return SystemResult(
        system, positivity, decay, found, synthesis=synthesis, certificate=certificate, seconds=seconds, guided=rounds
    )
