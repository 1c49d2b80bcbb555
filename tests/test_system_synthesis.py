"""A system's V synthesised from a basis, or a Farkas certificate that the basis has none (certify/systems/
synthesis.py, docs/theory.md §10.5); and the shipped discontinuous integral example: a synthesised V certified on
the whole sphere."""

from __future__ import annotations

import copy
from fractions import Fraction

import pytest

from certify.systems import ProofOptions, certify_system, define_system, load_system, monomials
from certify.systems.synthesis import _Rows, farkas_bound, synthesise_lyapunov

HALF = Fraction(1, 2)
K1, K2 = Fraction(3, 2), Fraction(11, 10)


def _super_twisting(basis):
    return define_system(
        name="st",
        states={"x1": 2, "x2": 1},
        degree=-1,
        rhs=lambda x, d, xp: [-K1 * xp.sig(x[0], HALF) + x[1], -K2 * xp.sign(x[0])],
        basis=basis,
        lyapunov_degree=2,
    )


def _small_basis():
    """The perturbed discontinuous integral loop (examples/discontinuous_integral.py) with the 9 even C^1
    monomials of degree 5 with at most two factors on the exponent grid 1/2: they admit no V."""
    from examples.discontinuous_integral import WEIGHTS, rhs

    return define_system(
        name="dic, small basis",
        states=WEIGHTS,
        degree=-1,
        rhs=rhs,
        perturbations={"delta": (-1, 1)},
        basis=monomials(tuple(WEIGHTS.values()), 5),
        lyapunov_degree=5,
    )


def test_a_basis_too_small_has_no_V_and_a_farkas_certificate_says_so():
    system = _small_basis()
    assert len(system.basis) == 9
    result = synthesise_lyapunov(system)
    assert result.status == "infeasible" and result.lyapunov is None, result.message
    assert "Farkas bound" in result.message
    assert farkas_bound(_Rows(system), result.farkas) <= 0  # recomputed from the certificate's own data
    # The certificate is about its points and multipliers: with the flow multipliers cut down to one point it
    # proves nothing (the bound is positive).
    forged = copy.deepcopy(result.farkas)
    forged["flow_points"], forged["y"] = forged["flow_points"][:1], forged["y"][:1]
    assert farkas_bound(_Rows(system), forged) > 0


def test_no_V_in_the_basis_is_exit_2_with_the_certificate(capsys):
    result = certify_system(_small_basis(), ProofOptions(samples=4000))
    assert not result.certified and result.positivity is None and result.synthesis.status == "infeasible"
    assert result.to_dict()["synthesis"]["farkas"]["checked_bound"] <= 0


def test_moreno_osorio_terms_give_a_V_that_is_then_certified():
    basis = lambda x, xp: [xp.abs(x[0]), xp.sig(x[0], HALF) * x[1], x[1] * x[1]]  # noqa: E731
    result = certify_system(
        _super_twisting(basis), ProofOptions(samples=4000, max_boxes=200_000), synthesis_options=dict(fresh=20_000)
    )
    assert result.synthesis.status == "found" and result.certified and result.c > 0


@pytest.mark.slow  # 36 s of CPU time (measured with a loaded machine: 3.5 min of wall time)
def test_the_discontinuous_integral_controller_gets_a_synthesised_V_certified_on_the_whole_sphere():
    """examples/discontinuous_integral.py without the perturbation: the 20 monomials give a V, and V > 0 and
    Vdot <= -c V^(4/5) are proved for every Filippov selection at x1 = 0."""
    system = load_system("examples/discontinuous_integral.py", "NOMINAL")
    result = certify_system(system, ProofOptions(samples=8000), synthesis_options=dict(fresh=50_000))
    assert result.synthesis.status == "found", result.synthesis.message
    assert result.certified, (result.positivity, result.decay)
    assert result.decay.gap <= 0.01 and result.c > 0.1


@pytest.mark.slow  # the README's command: 5 minutes of CPU time
def test_the_perturbed_discontinuous_integral_V_of_the_samples_is_refuted_next_to_the_switching_surface():
    """examples/discontinuous_integral.py with |delta| <= 1: the V of degree 6 (33 monomials) holds at every fresh
    sample of the synthesis, and the prover's sampler refutes it in 50 digits next to x1 = 0 (README)."""
    result = certify_system(load_system("examples/discontinuous_integral.py"), synthesis_options=dict(fresh=50_000))
    assert result.synthesis.status == "found", result.synthesis.message
    assert result.positivity.status == "certified" and result.decay.status == "refuted"
    point = result.decay.point
    assert float(point["value"]) < 0 and abs(point["state"]["x1"]) < 0.01 and abs(point["state"]["x3"]) == 1


@pytest.mark.slow
def test_with_the_perturbation_no_V_of_degree_5_is_found_and_a_farkas_certificate_says_so():
    result = certify_system(load_system("examples/discontinuous_integral.py", "DEGREE_5"))
    assert result.synthesis.status == "infeasible" and result.synthesis.farkas["checked_bound"] <= 0


@pytest.mark.slow
def test_a_synthesised_V_proves_the_super_twisting_gains_for_every_delta_up_to_one():
    """examples/super_twisting.py PERTURBED: where the Moreno-Osorio V stops (|delta| < 0.684), a V of degree 4
    from eight monomials is certified on the whole sphere for |delta| <= 1 (Seeber and Horn's setting)."""
    result = certify_system(
        load_system("examples/super_twisting.py", "PERTURBED"),
        ProofOptions(samples=8000),
        synthesis_options=dict(fresh=50_000),
    )
    assert result.synthesis.status == "found" and len(result.system.lyapunov.terms) <= 8
    assert result.certified and result.c > 0.01 and result.decay.gap <= 0.01
    assert result.system.perturbations[0].lo == -1 and result.system.perturbations[0].hi == 1


@pytest.mark.slow
def test_rounds_that_run_out_hand_the_last_V_to_the_proof_as_a_candidate():
    """One round on the perturbed discontinuous integral loop leaves violations of the strict cut: the status says
    not converged, and the last V (positive margin on the LP's points) is the candidate the proof judges."""
    system = load_system("examples/discontinuous_integral.py")
    result = synthesise_lyapunov(system, samples=4000, positivity_samples=1000, fresh=20_000, rounds=1)
    assert result.status == "not_converged" and result.eta > 0 and result.lyapunov is not None
    assert "candidate" in result.message and len(result.theta) == len(system.basis)
