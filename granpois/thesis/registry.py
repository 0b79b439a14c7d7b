"""The investigations written into docs/THESIS.md, in the thesis' order: one per disagreement between the
thesis and our runs, each saying what was tested and what it showed."""

from __future__ import annotations

from . import inv_chapter5, inv_steady, inv_vdf
from .investigations import Investigation


def registry() -> list[Investigation]:
    """Every investigation, in the thesis' order."""
    return [
        Investigation("steady-state", "Steady state: collisions, E(t) drift and energy balance in every window",
                      ("every sweep",), inv_steady.steady_state),
        *inv_vdf.INVESTIGATIONS,
        Investigation("exponent-halves", "Run length: the slip exponent over the two halves of the window",
                      ("4.5-alpha-0.99", "4.5-alpha-0.95", "4.5-alpha-0.9"),
                      inv_steady.exponent_halves),
        Investigation("plates-timing", "Chapter 5: the plates' sequence of waves against the initial temperature",
                      ("5.4-plates-waves", "5.4-plates-asymmetric"), inv_chapter5.plates_timing),
        Investigation("duct-sign", "Chapter 5: the square duct at both signs of beta_w the thesis gives",
                      ("5.4-duct-square", "5.4-duct-slug"), inv_chapter5.duct_sign),
    ]
