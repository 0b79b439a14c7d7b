"""Analyses of run directories: `bin` (profiles and whole-run quantities), `vdf` (velocity distributions),
`spectrum` (density-wave power spectra).

Modules: `frames` (run metadata, frames streamed in chunks), `binning` (bin grids and per-bin sums,
shared by every analysis), `stats` (blocks, the block jackknife, the blocking criterion, weighted fits),
`output` (CSV tables and summary TOML with provenance, written atomically), `profiles` (the `granpois
bin` analysis: fields, whole-run quantities, block-averaged error bars, output files), `kinetic`
(contact values and mean free paths), `vdf` (a package: bins, moments, tails, peaks, run, tables),
`spectrum` (`granpois spectrum`), `isosurface` (3D density fields and their marching-cubes surfaces;
scikit-image, extra `thesis`).
"""
