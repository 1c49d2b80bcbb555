"""The modified Hong's controller (paper section ``Hong1`` with its commented LaTeX; docs/theory.md §1.2).

Levels ``1..r-1`` are Hong's. The last level switches on
``s = sign(z_r - v_{r-1})``::

    w_r = (|z_r|^b + M) s,                 b = beta_{r-1}
    W_r = |sig(z_r)^{b+1} - sig(v_{r-1})^{b+1}|/(b+1) + M |z_r - v_{r-1}|
    u0  = -l_r sig(w_r)^{alpha_r/b}

Two readings of ``M``, each its own class:

- ``modified-hong`` (:class:`ModifiedHong`), as printed:
  ``M = |vbar_{r-1}|^b`` with ``vbar_{k} = l_k (|z_k|^{beta_{k-1}} + |vbar_{k-1}|^{beta_{k-1}})^{alpha_k/beta_{k-1}}``.
  For ``r >= 3`` the gradient of ``V1`` is unbounded near ``{w_{r-1} = 0}``
  (the factor ``|w_{r-1}|^{alpha_{r-1}/beta_{r-2} - 1}`` is not cancelled), so
  ``V1dot`` is unbounded above there and H1 fails whatever the gains; on that
  set itself the formulas return ``inf`` (or NaN where ``M = 0`` too).
- ``modified-hong-v`` (:class:`ModifiedHongV`): ``M = |v_{r-1}|^b``, which
  removes the singularity. Both coincide for ``r = 2`` (and equal Hong for ``r = 1``).
"""

from __future__ import annotations

from .hong import Levels, Top

__all__ = ["ModifiedHong", "ModifiedHongV"]


class _Switching(Levels):
    """The switching last level shared by both readings."""

    switching = True

    def top_level(self, z, v, xp, switch, w=None) -> Top:
        """The switching last level; ``w`` is always ``None``: ``Levels._all_levels`` refuses a switching ``w_r``
        as a coordinate."""
        r, ex = self.r, self.exponents
        b, zr = ex.beta[r - 1], z[r - 1]
        if r == 1:
            s = xp.sign(zr) if switch is None else switch(zr)
            K = xp.pow_abs(zr, b)
            return Top(
                w=K * s,
                W=xp.pow_abs(zr, b + 1) / xp.const(b + 1),
                u0=-self.gains[0] * xp.pow_abs(K, ex.a(1)) * s,
                flow=self._flow(K, s, xp),
                G=None,
                R=None,
            )
        vp = v[r - 2]
        s = xp.sign(zr - vp) if switch is None else switch(zr - vp)
        M, G, R, extra = self._level_term(z, v, s, xp)
        K = xp.pow_abs(zr, b) + M
        Wr = xp.abs(xp.sig(zr, b + 1) - xp.sig(vp, b + 1)) / xp.const(b + 1) + M * xp.abs(zr - vp)
        u0 = -self.gains[r - 1] * xp.pow_abs(K, ex.a(r)) * s
        return Top(w=K * s, W=Wr, u0=u0, flow=self._flow(K, s, xp), G=G, R=R, grad_extra=extra)

    def _flow(self, K, s, xp):
        """``w_r u0 = -l_r K^{1 + a} s^2`` (one factor ``s^2`` for the two occurrences of the switch)."""
        return -self.gains[self.r - 1] * xp.pow_abs(K, 1 + self.exponents.a(self.r)) * xp.pow_abs(s, 2)

    def _v_reading(self, z, v, s, xp):
        """``M = |v_{r-1}|^b``; the adjoint of ``v_{r-1}`` is
        ``|v_{r-1}|^{b-1}(-2 s |v_{r-1}| + b sign(v_{r-1}) |z_r - v_{r-1}|)``."""
        b = self.exponents.beta[self.r - 1]
        vp, zr = v[self.r - 2], z[self.r - 1]
        M = xp.pow_abs(vp, b)
        G = -2 * s * xp.abs(vp) + xp.const(b) * xp.sign(vp) * xp.abs(zr - vp)
        return M, G, None, None


class ModifiedHongV(_Switching):
    """Modified Hong with ``M = |v_{r-1}|^{beta_{r-1}}`` (the reading the paper's simulations match)."""

    name = "modified-hong-v"

    def _level_term(self, z, v, s, xp):
        return self._v_reading(z, v, s, xp)


class ModifiedHong(_Switching):
    """Modified Hong as printed, ``M = |vbar_{r-1}|^{beta_{r-1}}``."""

    name = "modified-hong"

    def _level_term(self, z, v, s, xp):
        r, ex, l = self.r, self.exponents, self.gains
        if r == 2:  # Q_1 = l_1^{beta_1} |z_1| = |v_1|^{beta_1}: the readings coincide.
            return self._v_reading(z, v, s, xp)
        # Q_k = |vbar_k|^{beta_k}: Q_1 = l_1^{beta_1} |z_1|^{alpha_1 beta_1}, Q_k = l_k^{beta_k} S_k^{c_k},
        # S_k = |z_k|^{beta_{k-1}} + Q_{k-1}, c_k = alpha_k beta_k / beta_{k-1}.
        lb = [xp.pow_abs(xp.const(l[k - 1]), ex.beta[k]) for k in range(1, r)]
        e1 = ex.alpha[0] * ex.beta[1]
        Q = lb[0] * xp.pow_abs(z[0], e1)
        dQ_dz = [lb[0] * xp.const(e1) * xp.sig(z[0], e1 - 1)]
        dQ_dQ = []
        for k in range(2, r):
            c, bk = ex.e(k) + 1, ex.beta[k - 1]
            S = xp.pow_abs(z[k - 1], bk) + Q
            Q = lb[k - 1] * xp.pow_abs(S, c)
            slope = lb[k - 1] * xp.const(c) * xp.pow_abs(S, c - 1)
            dQ_dQ.append(slope)
            dQ_dz.append(slope * xp.const(bk) * xp.sig(z[k - 1], bk - 1))
        vp, zr = v[r - 2], z[r - 1]
        adj = xp.abs(zr - vp)  # dW_r/dM
        extra = [None] * (r - 1)
        for k in range(r - 1, 0, -1):
            extra[k - 1] = adj * dQ_dz[k - 1]
            if k > 1:
                adj = adj * dQ_dQ[k - 2]
        return Q, -s * xp.abs(vp), -s * Q, tuple(extra)
