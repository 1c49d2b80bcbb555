"""The families of synthesised Lyapunov functions (docs/theory.md §1.3, §1.4): chain monomials in the states and
Hong's errors, their homogeneity, gradients and regularity on the singular sets, H2 by construction for the
separable families and not for ``free``, exact Farkas refutations, and the search over families."""

from dataclasses import replace
from fractions import Fraction

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_controllers import sphere_points

from certify.api import certify_tuning
from certify.core.results import Status
from certify.rigorous.charts import error_levels
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.sampled.stage import CheckOptions
from certify.synthesis import cutting_planes as S
from certify.synthesis.farkas import check_infeasibility
from controllers import Weights, components, make_controller
from controllers.arith.floats import mpmath_namespace, numpy_namespace
from controllers.arith.interval import Interval, interval_namespace
from controllers.chain_monomials import ChainMonomial, ChainPoint
from controllers.synthesised import FAMILIES, Synthesised, default_basis, error_basis, free_basis
from controllers.validation import InvalidParameterError

FAST = S.SynthesisOptions(samples=4_000, positivity_samples=1_000, batch=20_000, fresh=40_000, cuts=200)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _free(r, rng, name="hong", scale=0.1):
    base = make_controller(name, r, rng.uniform(0.5, 5.0, size=r))
    basis = free_basis(base)
    return Synthesised(base, basis, scale * rng.uniform(-1, 1, size=len(basis)), "free")


def _point(base, z, xp=numpy_namespace):
    z, v, w, top, _ = base.last_level(z, xp)
    return ChainPoint(base, z, v, w, top=top, xp=xp)


def _singular_sets(base, n, rng):
    """Points of the sphere on the sets where the chain variables are least regular, each a set of its own:
    the hyperplanes ``z_k = 0``, the error surfaces ``w_k = 0`` (``z_k = v_{k-1}``, the last one the switching
    surface) and their intersections."""
    r, out = base.r, []
    for k in range(1, r + 1):
        for kind in ("z", "w") if k >= 2 else ("z",):
            z = sphere_points(r, n, rng)
            also = rng.integers(1, r + 1, size=n)  # a second set for half of the points
            for level in sorted({k, *also[: n // 2]}):
                pick = np.arange(n) if level == k else np.flatnonzero(also == level)
                pick = pick[pick < n // 2] if level != k else pick
                if kind == "z" or level == 1:
                    z[pick, level - 1] = 0.0
                else:
                    padded = z.copy()
                    padded[:, level - 1 :] = 0.0
                    v = base.lower_levels(components(padded), numpy_namespace)[0][level - 2]
                    z[pick, level - 1] = v[pick]
            out.append(z)
    z = np.concatenate(out)
    z = z[np.any(z != 0, axis=1)]
    return Weights(r).project(z)


@settings(max_examples=15, deadline=None)
@given(r=st.integers(2, 4), seed=seeds, eps=st.floats(0.05, 20.0))
def test_chain_monomials_are_homogeneous_of_hongs_degree_with_gradients_of_degree_B_minus_p(r, seed, eps):
    rng = np.random.default_rng(seed)
    base = make_controller("hong", r, rng.uniform(0.5, 5.0, size=r))
    x = sphere_points(r, 32, rng) * rng.uniform(0.2, 3.0, size=(32, 1))
    w = Weights(r)
    m, p = base.exponents.degree, w.p
    a, b = _point(base, components(x)), _point(base, components(w.dilate(x, eps)))
    for phi in free_basis(base):
        if not isinstance(phi, ChainMonomial):
            continue
        assert phi.degree(base) == m
        (va, ga), (vb, gb) = phi.evaluate(a), phi.evaluate(b)
        np.testing.assert_allclose(vb, eps ** float(m) * va, rtol=1e-9, atol=1e-12, err_msg=phi.name)
        for j in range(r):
            expect = eps ** float(m - p[j]) * ga[j]
            np.testing.assert_allclose(gb[j], expect, rtol=1e-8, atol=1e-10 * (1 + np.abs(expect).max()))


@settings(max_examples=10, deadline=None)
@given(r=st.integers(2, 4), seed=seeds)
def test_free_V_gradient_matches_50_digit_differences(r, seed):
    rng = np.random.default_rng(seed)
    ctrl = _free(r, rng)
    point = sphere_points(r, 1, rng)[0]
    t = ctrl.terms(components(point))
    if any(abs(float(wk)) < 1e-3 for wk in t.w) or min(abs(point)) < 1e-3 or not float(t.V0) > 1e-3:
        return  # too close to a singular set for a difference quotient, or V not positive
    h = mpmath.mpf("1e-18")
    with mpmath.workdps(50):
        for j in range(r):
            up, down = [mpmath.mpf(float(c)) for c in point], [mpmath.mpf(float(c)) for c in point]
            up[j] += h
            down[j] -= h
            ref = (ctrl.terms(tuple(up), mpmath_namespace).V1 - ctrl.terms(tuple(down), mpmath_namespace).V1) / (2 * h)
            assert abs(float(t.grad_V1[j]) - float(ref)) <= 1e-7 * max(1.0, abs(float(ref))), (j, float(ref))


@pytest.mark.parametrize("r", [2, 3, 4])
def test_error_gradients_match_50_digit_differences_and_are_finite_on_the_singular_sets(r):
    """``w_k`` (``k >= 2``) is C^1: its fused gradient matches difference quotients away from the singular sets
    and stays finite on them (``z_j = 0``, ``w_j = 0`` and their intersections, sampled as sets of their own)."""
    rng = np.random.default_rng(r)
    base = make_controller("hong", r, rng.uniform(0.5, 5.0, size=r))
    h = mpmath.mpf("1e-20")
    for point in sphere_points(r, 6, rng):
        with mpmath.workdps(50):
            mp = tuple(mpmath.mpf(float(c)) for c in point)
            p = _point(base, mp, mpmath_namespace)
            for k in range(2, r + 1):
                g = p.gradient(("w", k))
                for j in range(r):
                    up, down = list(mp), list(mp)
                    up[j] += h
                    down[j] -= h
                    diff = (
                        (_point(base, tuple(up), mpmath_namespace).w[k - 1])
                        - _point(base, tuple(down), mpmath_namespace).w[k - 1]
                    )
                    assert abs(g[j] - diff / (2 * h)) <= mpmath.mpf(10) ** -12 * max(1, abs(g[j])), (k, j)
    singular = _singular_sets(base, 200, rng)
    p = _point(base, components(singular))
    for k in range(2, r + 1):
        assert all(np.all(np.isfinite(g)) for g in p.gradient(("w", k))), k


@pytest.mark.parametrize("r", [2, 3, 4])
def test_last_flow_is_dr_phi_times_u0_and_finite_on_the_switching_surface(r):
    """The fused ``d_r phi u0`` of each monomial that holds ``z_r`` or ``w_r`` equals the product of its ``d_r`` with
    ``u0``, and stays finite where ``w_r = 0`` (where ``|w_r|^(a - 1)`` meets the steep ``u0``)."""
    rng = np.random.default_rng(10 + r)
    base = make_controller("hong", r, rng.uniform(0.5, 5.0, size=r))
    z = components(np.concatenate([sphere_points(r, 500, rng), _singular_sets(base, 100, rng)]))
    p = _point(base, z)
    for phi in free_basis(base):
        if not (isinstance(phi, ChainMonomial) and phi.uses_last(r)):
            continue
        _, grad = phi.evaluate(p)
        fused = phi.last_flow(p)
        assert np.all(np.isfinite(fused)), phi.name
        np.testing.assert_allclose(fused, grad[-1] * p.top.u0, rtol=1e-9, atol=1e-12, err_msg=phi.name)


@pytest.mark.parametrize("family", ["energies", "errors"])
@pytest.mark.parametrize("name", ["hong", "modified-hong-v"])
def test_separable_families_have_dr_V_equal_to_w_r_so_H2_holds_by_construction(family, name):
    """On the sphere and on its singular sets (the switching surface among them): ``d_r V1 = V^(lam-1) w_r`` for
    every theta, so ``d_r V1 u0 <= 0``; the factored H2 agrees with the product."""
    rng = np.random.default_rng(len(family) + len(name))
    for r in (2, 3, 4):
        base = make_controller(name, r, rng.uniform(0.5, 5.0, size=r))
        basis = FAMILIES[family].basis(base)
        ctrl = Synthesised(base, basis, rng.uniform(0, 1, size=len(basis)), family)
        assert ctrl.h2_by_construction
        z = np.concatenate([sphere_points(r, 400, rng), _singular_sets(base, 60, rng)])
        z = z[~base.near_switching(components(z), rtol=1e-6)] if base.switching else z
        t = ctrl.terms(components(z))
        np.testing.assert_array_equal(t.drV1, np.abs(t.V0) ** float(base.exponents.lam - 1) * t.w[-1])
        assert np.all(t.drV1 * t.u0 <= 0) and np.all(ctrl.drV1_u0(t) <= 0)
        np.testing.assert_allclose(ctrl.drV1_u0(t), t.drV1 * t.u0, rtol=1e-9, atol=1e-12)


def test_free_family_H2_is_the_product_and_can_fail():
    """With a term in ``z_r`` the factored form no longer holds: H2 is the product ``d_r V1 u0``, checked like any
    hypothesis; a V built to violate it (``d_r V != 0`` on the switching surface) does so on samples."""
    rng = np.random.default_rng(4)
    base = make_controller("hong", 3, (1.0, 2.0, 8.0))
    m, p = base.exponents.degree, base.weights.p
    cross = ChainMonomial((("z", 1, (m - p[2]) / p[0], True), ("z", 3, Fraction(1), True)))  # sig(z1)^(5/4) z3
    ctrl = Synthesised(base, (cross,), (5.0,), "free")
    assert not ctrl.h2_by_construction and cross.degree(base) == m
    t = ctrl.terms(components(sphere_points(3, 2_000, rng)))
    np.testing.assert_array_equal(ctrl.drV1_u0(t), t.drV1 * t.u0)
    assert np.max(ctrl.drV1_u0(t)) > 0


def test_chain_monomials_reject_non_C1_factors():
    with pytest.raises(InvalidParameterError):
        ChainMonomial((("z", 2, Fraction(1), False),))  # |z|^1
    with pytest.raises(InvalidParameterError):
        ChainMonomial((("w", 1, Fraction(2), True),))  # w_1 = sig(z_1)^{beta_0} is not C^1
    with pytest.raises(InvalidParameterError):
        ChainMonomial((("z", 2, Fraction(1, 2), True),))


@pytest.mark.parametrize("r", [3, 4])
def test_a_V_read_back_without_its_family_is_labelled_by_the_least_family_holding_its_basis(r):
    base = make_controller("hong", r, [1.0, 2.0, 4.0, 8.0][:r])
    for name, basis in (("energies", default_basis), ("errors", error_basis), ("free", free_basis)):
        terms = basis(base)
        spec = Synthesised(base, terms, [0.0] * len(terms), name).spec()
        del spec["family"]
        assert Synthesised.from_spec(base, spec).family == name
        for label in FAMILIES:
            spec["family"] = label
            if list(FAMILIES).index(label) < list(FAMILIES).index(name):
                with pytest.raises(InvalidParameterError, match=f"only '{name}' holds"):
                    Synthesised.from_spec(base, spec)
            else:
                assert Synthesised.from_spec(base, spec).family == label


def test_free_synthesised_V_round_trips_through_its_spec_and_is_mirror_symmetric():
    rng = np.random.default_rng(7)
    ctrl = _free(4, rng)
    again = Synthesised.from_spec(ctrl.base, ctrl.spec())
    assert again.family == "free" and again.basis == ctrl.basis and again.theta == ctrl.theta
    assert ctrl.mirror_symmetric and all(phi.even for phi in ctrl.basis)
    z = sphere_points(4, 300, rng)
    a, b = ctrl.terms(components(z)), ctrl.terms(components(-z))
    np.testing.assert_allclose(a.V0, b.V0, rtol=1e-12)
    np.testing.assert_allclose(a.V1dot, b.V1dot, rtol=1e-9, atol=1e-12)
    u0, drV1 = ctrl.feedback(components(z))
    np.testing.assert_allclose(drV1, a.drV1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(u0, a.u0, rtol=1e-12)


def test_interval_enclosures_of_a_free_V_contain_the_point_values():
    rng = np.random.default_rng(9)
    ctrl = _free(3, rng)
    centre = np.concatenate([sphere_points(3, 150, rng), _singular_sets(ctrl.base, 10, rng)])
    width = 10.0 ** rng.uniform(-6, -2, size=centre.shape)
    lo, hi = np.clip(centre - width, -1, 1), np.clip(centre + width, -1, 1)
    boxes = ctrl.terms(tuple(Interval(lo[:, j], hi[:, j]) for j in range(3)), interval_namespace)
    inside = lo + rng.random(lo.shape) * (hi - lo)
    points = ctrl.terms(components(inside))
    for key in ("V0", "V1dot"):
        assert np.all(getattr(boxes, key).contains(getattr(points, key))), key
    assert np.all(boxes.drV1.contains(points.drV1))


@pytest.mark.parametrize("controller", ["hong", "modified-hong-v"])
@pytest.mark.parametrize("family", ["energies", "errors"])
def test_separable_families_are_refuted_at_the_papers_example_by_an_exact_farkas_certificate(family, controller):
    """docs/theory.md §1.4: at r = 4, l = (1, 1, 4, 8) no ``F + W_r`` of these families decreases on the samples,
    with Hong's ``u0`` or with the modified controller's ``v``-reading; the certificate's bound, recomputed in exact
    rationals from 50-digit rows, is negative."""
    base = make_controller(controller, 4, (1.0, 1.0, 4.0, 8.0))
    syn = S.synthesise(base, replace(FAST, family=family))
    assert syn.status == "infeasible" and syn.family == family
    assert check_infeasibility(base, FAMILIES[family].basis(base), syn.infeasibility) < -100


def test_free_family_certificate_holds_positivity_rows_of_R_r_and_is_checked_exactly():
    """At r = 3, l = (1, 2, 1) even the free family has no member: its Farkas certificate keeps ``V >= eps`` at
    points of the sphere of ``R^r`` (rows ``F + W_r``), and dropping them breaks it."""
    base = make_controller("hong", 3, (1.0, 2.0, 1.0))
    syn = S.synthesise(base, replace(FAST, family="free"))
    cert = syn.infeasibility
    assert syn.status == "infeasible" and cert.eps == FAMILIES["free"].eps > FAST.eps
    assert cert.positivity_points and all(len(p) == 3 for p in cert.positivity_points)
    basis = free_basis(base)
    assert check_infeasibility(base, basis, cert) <= 0
    assert check_infeasibility(base, basis, replace(cert, mu=tuple(0.0 for _ in cert.mu))) > 0


@pytest.mark.slow
def test_richer_families_reach_gains_the_energies_cannot():
    """r = 3, l = (1, 2, 3): energies and errors are refuted (exact Farkas bounds), the free family has a member
    on samples (docs/theory.md §1.4)."""
    base = make_controller("hong", 3, (1.0, 2.0, 3.0))
    out = {f: S.synthesise(base, replace(FAST, family=f)) for f in FAMILIES}
    assert out["energies"].status == "infeasible" and out["errors"].status == "infeasible"
    assert out["free"].status == "found" and out["free"].rate > 0
    assert len(error_basis(base)) > len(FAMILIES["energies"].basis(base))


@pytest.mark.slow
def test_family_search_records_each_refuted_family_and_stops_at_the_first_that_holds():
    result = certify_tuning(
        3,
        "hong",
        (1.0, 2.0, 3.0),
        options=CheckOptions(samples=4_000),
        rigor=None,
        lyapunov="synthesised",
        synthesis=FAST,
        families=tuple(FAMILIES),
    )
    search = result.synthesis["search"]
    assert [a["family"] for a in search] == ["energies", "errors", "free"]
    assert [a["synthesis"] for a in search] == ["infeasible", "infeasible", "found"]
    assert all(a["farkas_bound"] < 0 for a in search[:2]) and search[2]["farkas_bound"] is None
    assert result.synthesis["family"] == "free" and result.hypotheses.H1.status is Status.SAMPLED
    # H2 is no hypothesis of Theorem 1 at kP = 1: Theorem 1 is sampled whatever H2 says.
    assert result.theorem1.status in (Status.SAMPLED, Status.REFUTED)


def test_a_search_attempt_keeps_the_sampled_c_apart_from_the_certified_one():
    """Once H1 is proved, ``H1.c`` holds the certified bound and ``H1.c_sampled`` the sampled minimum: the
    search record's ``c_sampled`` must be the latter (it was the certified bound, labelled sampled)."""
    from types import SimpleNamespace

    from certify.core.results import H1
    from certify.pipeline import family_attempt

    proved = H1(Status.CERTIFIED, c=0.02, argmin=None, c_sampled=0.09, c_certified=0.02)
    found = SimpleNamespace(synthesis={"status": "found"}, hypotheses=SimpleNamespace(H1=proved))
    attempt = family_attempt("energies", found)
    assert (attempt["c_sampled"], attempt["c_certified"]) == (0.09, 0.02)
    sampled = H1(Status.SAMPLED, c=0.09, argmin=None)  # no rigorous stage: c is the sampled value
    attempt = family_attempt("energies", SimpleNamespace(synthesis={}, hypotheses=SimpleNamespace(H1=sampled)))
    assert (attempt["c_sampled"], attempt["c_certified"]) == (0.09, None)


def test_theorem1_uses_H2_only_for_kP_above_one():
    """docs/theory.md §2: ``a = (3/2) V^(1/2) (V1dot + (kP - 1) d_r V1 u0)``: H2 is needed only when kP > 1."""
    from certify.core.results import H1, H2, H3, Hypotheses

    hyp = Hypotheses(
        H1(Status.SAMPLED, c=0.1, argmin=None),
        H2(Status.REFUTED, max_drV1_u0=1.0, argmax=()),
        H3(Status.SAMPLED, v1=1.0, argmax=()),
        samples=1,
    )
    assert hyp.hold_for(1.0) and not hyp.hold_for(1.5)
    assert hyp.needed(1.0) == (hyp.H1, hyp.H3)


def test_family_option_is_refused_where_no_V1_is_synthesised(capfd, tmp_path):
    from certify.cli import main

    check = ["check", "--order", "2", "--gains", "1,2", "--samples", "200", "--no-rigorous", "--family", "free"]
    for extra in ([], ["--lyapunov", "synthesised", "--lyapunov-from", str(tmp_path / "v1.json")]):
        capfd.readouterr()
        assert main(check + extra) == 1
        err = capfd.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "`--family`" in err[0], err


def test_a_free_V_is_proved_positive_on_charts_of_z_and_its_flow_on_error_charts():
    """docs/theory.md §6.5: the free family's monomials of ``z_r`` are only Hoelder where ``z_r = 0``, a curved
    surface in error coordinates, so its ``V > 0`` and H3's ``v1`` (functions of ``V`` alone) are proved on
    charts of ``z``; the separable families and every flow constant keep the error coordinates."""
    rng = np.random.default_rng(4)
    free = _free(4, rng)
    energies = Synthesised(free.base, default_basis(free.base), [0.0] * len(default_basis(free.base)))

    def errors(ctrl, constant):
        return {chart.errors for chart in ConstantObjective(constant, ctrl).every_chart()}

    assert errors(free, Constant.POSITIVITY) == errors(free, Constant.V1) == {()}
    assert errors(free, Constant.C) == errors(energies, Constant.C) != {()}
    assert errors(energies, Constant.POSITIVITY) == {error_levels(4, free.switching)} != {()}
