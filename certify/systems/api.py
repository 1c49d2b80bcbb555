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
from dataclasses import dataclass, field

from certify.core.outputs import SystemOutput
from certify.core.workers import LocalPool
from certify.rigorous.optimise import SignClaim
from controllers.validation import InvalidParameterError

from .certificate import certificate_data
from .checks import Finding, check_system, findings
from .objectives import SystemObjective
from .proofs import ProofOptions, Statement, prove_statement
from .synthesis import SynthesisResult, synthesise_lyapunov
from .system import System, system_to_data
from .text import readable

__all__ = ["SystemResult", "certify_system"]


@dataclass(frozen=True)
class SystemResult:
    """What :func:`certify_system` found: the system (with its synthesised ``V``), the statements ``V > 0`` and
    the decay, the smoothness findings, the synthesis record, the certificate data (when asked)."""

    system: System
    positivity: Statement | None
    decay: Statement | None
    findings: tuple[Finding, ...]
    synthesis: SynthesisResult | None = None
    certificate: dict | None = field(default=None, repr=False)
    seconds: float = 0.0

    @property
    def certified(self) -> bool:
        """``V > 0`` and the decay inequality both certified."""
        return all(s is not None and s.status == "certified" for s in (self.positivity, self.decay))

    @property
    def c(self) -> float | None:
        """The certified ``c`` of ``Vdot <= -c V^(1 + degree/m)`` (``None`` unless certified)."""
        return self.decay.lower if self.decay is not None and self.decay.status == "certified" else None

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
            synthesis=None if self.synthesis is None else self.synthesis.to_dict(),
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


def certify_system(
    system: System,
    options: ProofOptions = ProofOptions(),
    *,
    claim_c: float | None = None,
    synthesis_options: dict | None = None,
) -> SystemResult:
    """Check, synthesise if asked, sample and prove ``system`` (module docstring). ``claim_c``: prove
    ``Vdot <= -claim_c V^(1 + degree/m)`` (default: ``c > 0``, with ``c`` the certified minimum);
    ``synthesis_options``: keyword arguments of :func:`~certify.systems.synthesis.synthesise_lyapunov`."""
    clock = time.perf_counter()
    if not isinstance(system, System):
        raise InvalidParameterError(f"`system` must be a certify.systems.System, got {type(system).__name__}")
    check_system(system, seed=options.seed)
    synthesis = None
    if system.lyapunov is None:
        extra = dict(seed=options.seed, progress=options.progress) | dict(synthesis_options or {})
        synthesis = synthesise_lyapunov(system, **extra)
        if synthesis.lyapunov is None:
            seconds = time.perf_counter() - clock
            return SystemResult(system, None, None, tuple(findings(system)), synthesis=synthesis, seconds=seconds)
        system = system.with_lyapunov(synthesis.lyapunov)
    pool = LocalPool(options.workers) if options.workers > 1 and options.rigorous else None
    try:
        positivity, decay, items = _statements(system, options, claim_c, pool.map if pool else map)
    finally:
        if pool is not None:
            pool.close()
    certificate = certificate_data(items) if options.keep and items else None
    found = tuple(findings(system))
    seconds = time.perf_counter() - clock
    return SystemResult(system, positivity, decay, found, synthesis=synthesis, certificate=certificate, seconds=seconds)
