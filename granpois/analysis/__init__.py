"""Analyses of run directories: `bin` (profiles and whole-run quantities); vdf and spectrum to follow.

Modules: `frames` (run metadata, frames streamed in chunks), `binning` (bin grids and per-bin sums,
shared by every analysis), `profiles` (the `granpois bin` analysis: fields, whole-run quantities,
block-averaged error bars, output files), `kinetic` (contact values and mean free paths).
"""
