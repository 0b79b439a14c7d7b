"""Elastic Poiseuille flow (anchors §4): bimodal temperature, momentum balance, viscosity."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..analysis import kinetic
from ..config import from_dict
from .core import Check, check
from .theory import enskog_viscosity_factor


POISEUILLE_BINS = 38  # bins 5 d wide; the engine sums the collisional stress in the same bins
POISEUILLE = dict(geometry="channel", nu=0.02, W_d=190.0, L_W=100.0 / 190.0, e_n=1.0, e_w=1.0, beta_w=0.0,
                  t_c=0.0, stress_bins=POISEUILLE_BINS, t_end=60000.0, frame_dt=2.0, checkpoint_dt=1e9, checkpoint_wall_s=1e9)
POISEUILLE_FROM = 1500.0  # E(t) is steady from t ~ 1200 on
POISEUILLE_LENGTH = {-0.9: dict(t_end=40000.0)}  # the hotter flow collides faster: as many collisions


@functools.lru_cache(maxsize=2)
def _poiseuille(beta_w: float = 0.0):
    """The anchors' P1/P2 channel (2D, nu = 0.02, W = 190, L = 100, elastic), run and binned.

    beta_w sets how much the walls dissipate and so g* (the flow heats until the walls remove the heat):
    0 gives g* ~ 0.019, -0.9 (nearly smooth walls, a hotter flow) g* ~ 0.008. Returns (y from the
    centreline, profiles dict, errors dict, lambda_0, T_centre, n_mean) restricted to the fit region
    |y| <= W/2 - 2 lambda, where the Knudsen layers have decayed.
    """
    import tempfile
    from pathlib import Path

    from ..analysis import profiles
    from ..simulation import Run

    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        run_dir = Path(tmp) / "run"
        Run.create(from_dict({**POISEUILLE, "beta_w": beta_w, **POISEUILLE_LENGTH.get(beta_w, {})}),
                   run_dir).advance(quiet=True)
        r = profiles.compute(run_dir, profiles.BinOptions(bins=(POISEUILLE_BINS,), t_from=POISEUILLE_FROM))
    W = POISEUILLE["W_d"]
    y = r.coords["y"] - W / 2
    nu_mean = float(np.mean(r.fields["nu"]))
    n_mean = float(kinetic.number_density(nu_mean, 2))
    lam = float(kinetic.mean_free_path_dilute(nu_mean, 2))  # dilute hard-disk mean free path (anchors §1.4)
    keep = np.abs(y) <= W / 2 - 2 * lam
    fields = {k: np.asarray(v)[keep] for k, v in r.fields.items()}
    errors = {k: np.asarray(v)[keep] for k, v in r.errors.items()}
    t_centre = float(np.mean(np.asarray(r.fields["T"])[np.abs(y) < lam]))
    return y[keep], fields, errors, lam, t_centre, n_mean


def _fit(x, values, errors, degree: int):
    """Weighted least-squares polynomial in x (weights 1/error^2): coefficients, highest power first, and
    their standard errors from the unscaled covariance (the errors taken as known)."""
    coef, cov = np.polyfit(x, values, degree, w=1.0 / np.asarray(errors), cov="unscaled")
    return coef, np.sqrt(np.diag(cov))


@check(quick=True)
def check_poiseuille_bimodality() -> Check:
    """The temperature has a local minimum at the centre: T/T_c = 1 + a y*^2 - b y*^4 with a > 0."""
    y, f, e, lam, t_c, _ = _poiseuille()
    ys = y / lam
    (c4, c2, c0), (d4, d2, d0) = _fit(ys ** 2, f["T"], e["T"], 2)  # T = c0 + c2 y*^2 + c4 y*^4
    g_star = lam / (2 * t_c)  # g = 1; v0^2 = 2 T_c
    bgk = 5.0 * g_star ** 2
    return Check("poiseuille_bimodality", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d, beta_w = 0 "
                 f"(anchors §4.3 P2); g* = g lambda0 / (2 T_c) = {g_star:.4f}",
                 f"t = 0 .. {POISEUILLE['t_end']:g}, binned from t = {POISEUILLE_FROM:g} in {POISEUILLE_BINS} bins; fit over "
                 f"|y| <= W/2 - 2 lambda0; a/T_c = {c2 / c0:.3g} +- {d2 / c0:.2g} (BGK: 5 g*^2 = {bgk:.3g})",
                 c2 / d2, 1.0, 5.0, 0.0,
                 "a local temperature minimum at the centre (the bimodal profile of Tij & Santos; Navier-Stokes has "
                 "a single maximum): the quadratic coefficient must be positive at >= 5 standard errors (anchors "
                 "§4.3 P2 (i)); measured is its significance a/sigma_a, passing at >= 5", one_sided=True).judge()


@check(quick=True)
def check_poiseuille_momentum_balance() -> Check:
    """The total shear stress (kinetic + collisional, per bin) against g times the integrated density."""
    y, f, e, lam, _, _ = _poiseuille()
    h = POISEUILLE["W_d"] / POISEUILLE_BINS
    G = np.cumsum(f["n"]) * h - f["n"] * h / 2  # g int n dy (g = 1) at the bin centres ...
    G -= f["n"].sum() * h / 2  # ... from the centreline (the fit region is symmetric about it)
    (slope, _), (d_slope, _) = _fit(G, f["Pxy"], e["Pxy"], 1)
    (kin, _), _ = _fit(G, f["n"] * f["Txy"], e["Pxy"], 1)
    share = float(np.sum(np.abs(f["Pxy_coll"])) / np.sum(np.abs(f["Pxy"])))
    return Check("poiseuille_momentum_balance", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d, beta_w = 0 "
                 "(anchors §4.1, §4.3 P1)", f"as poiseuille_bimodality, engine stress bins = the {POISEUILLE_BINS} bins; fit "
                 f"P_xy = s g int_0^y n dy' over |y| <= W/2 - 2 lambda0; collisional share of P_xy {share:.3f}; "
                 f"kinetic stress alone: s = {kin:.4f}", slope, d_slope, 1.0, math.hypot(0.01, 3 * d_slope),
                 "exact steady momentum balance dP_xy/dy = rho g (anchors §4.1): 1 % for the bin discretisation "
                 "of the integral (anchors P1), +3 standard errors").judge()


def _curvature_viscosity(beta_w: float) -> tuple[float, float, float]:
    """(eta / eta_0, its error, g*) from the bulk curvature: U = u0 - rho g y^2 / (2 eta) on the fit region."""
    y, f, e, lam, t_c, _ = _poiseuille(beta_w)
    (c2, u0), (dc2, du0) = _fit(y ** 2, f["Ux"], e["Ux"], 1)  # U = u0 + c2 y^2
    eta = float(np.mean(f["n"])) / (2 * -c2)  # rho = n (m = 1), g = 1, n averaged over the fit region
    eta0 = 0.5 * math.sqrt(t_c / math.pi) * 1.022  # first Sonine x the higher-order factor (anchors §4.1)
    return eta / eta0, eta / eta0 * dc2 / abs(c2), lam / (2 * t_c)


@check(quick=False)
def check_poiseuille_viscosity() -> Check:
    """Viscosity from the bulk curvature of U(y), extrapolated to g* -> 0, against Enskog's dilute value.

    Navier-Stokes is the limit g* -> 0: at finite g* the curvature carries rarefaction corrections
    (the same that make T(y) bimodal). Two runs that differ only in the walls' beta_w (g* = 0.019 and
    0.008) measure the curvature viscosity; a straight line in g* through both gives the limit.
    """
    (r1, e1, g1), (r2, e2, g2) = _curvature_viscosity(0.0), _curvature_viscosity(-0.9)
    w1, w2 = g2 / (g2 - g1), g1 / (g1 - g2)  # linear extrapolation to g* = 0: limit = w1 r1 + w2 r2
    limit, err = w1 * r1 + w2 * r2, math.hypot(w1 * e1, w2 * e2)
    quad = (r2 * g1 ** 2 - r1 * g2 ** 2) / (g1 ** 2 - g2 ** 2)  # the same limit if the correction ~ g*^2
    nu = POISEUILLE["nu"]
    expected = enskog_viscosity_factor(nu)
    return Check("poiseuille_viscosity", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d (anchors §4.3 P1), "
                 f"beta_w = 0 (g* = {g1:.4f}) and beta_w = -0.9 (g* = {g2:.4f})",
                 f"beta_w = 0 as poiseuille_bimodality, beta_w = -0.9 to t = 40000; fit U = u0 - rho g y^2 / (2 "
                 f"eta) over |y| <= W/2 - 2 lambda0: eta/eta0 = {r1:.4f} +- {e1:.2g} (g* = {g1:.4f}) and "
                 f"{r2:.4f} +- {e2:.2g} (g* = {g2:.4f}); measured: the straight-line limit g* -> 0 "
                 f"(a g*^2 law would give {quad:.4f})", limit, err, expected, math.hypot(0.05, 3 * err),
                 "Enskog's dilute hard-disk viscosity (1 + nu chi)^2/chi x eta0, eta0 = (1/2d) sqrt(mT/pi) x "
                 "1.022 (anchors §4.1, P1): 5 % for the higher Sonine factor, the extrapolation law (line or "
                 "g*^2 differ by ~2.5 %) and the 2D long-time tail, +3 standard errors").judge()
