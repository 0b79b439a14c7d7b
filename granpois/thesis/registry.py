"""The investigations written into docs/THESIS.md, in the thesis' order: one per disagreement between the
thesis and our runs, each saying what was tested and what it showed."""

from __future__ import annotations

from . import inv_chapter5, inv_lengths, inv_slip, inv_steady, inv_vdf
from .investigations import Investigation


def registry() -> list[Investigation]:
    """Every investigation, in the thesis' order."""
    return [
        Investigation("steady-state", "Steady state: collisions, E(t) drift and energy balance in every window",
                      ("every sweep",), inv_steady.steady_state),
        *inv_lengths.INVESTIGATIONS,
        *inv_vdf.INVESTIGATIONS,
        Investigation("exponent-halves", "Run length: the slip exponent over the two halves of the window",
                      ("4.5-alpha-0.99", "4.5-alpha-0.95", "4.5-alpha-0.9"),
                      inv_steady.exponent_halves),
        Investigation("slip-en", "Chapter 4: the slip velocity against e_n (Fig. 4.2a)", ("4.2-slip-en", "4.2a", "4.4b"),
                      inv_slip.run_slip_en),
        Investigation("plates-timing", "Chapter 5: the plates' sequence of waves against the initial temperature",
                      ("5.4-plates-waves", "5.4-plates-asymmetric"), inv_chapter5.plates_timing),
        Investigation("duct-sign", "Chapter 5: the square duct at both signs of beta_w the thesis gives",
                      ("5.4-duct-square", "5.22-duct-symmetric", "5.24-duct-asymmetric", "5.4-duct-slug"), inv_chapter5.duct_sign),
        Investigation("duct-corners", "Chapter 5: the square duct's corners against its centre (Fig. 5.2b)",
                      ("5.2-duct-corners-centre",), inv_chapter5.duct_corners),
        Investigation("thesis-errata", "Where the thesis contradicts itself", ("3.15", "3.17", "3.20", "Table 3.1",
                      "3.6", "5.7", "5.16", "5.17", "5.26"), inv_slip.run_errata),
        Investigation("coverage", "Coverage of chapters 3-5 by the findings", ("configs/thesis/findings.toml",),
                      inv_slip.run_coverage),
    ]
