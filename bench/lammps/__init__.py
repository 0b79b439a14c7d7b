"""`make bench-lammps`: granpois beside LAMMPS' GRANULAR package (soft-sphere DEM) on the same scenes.

contact: the spring-dashpot parameters for a given contact time, e_n, e_w and beta_w (formulas);
driver: one LAMMPS scene in-process; impacts: single collisions measured in LAMMPS (the restitution
checks); h5out: LAMMPS frames as a granpois run directory; scenes: the HCS and wall scenes in both
codes; figure, report: docs/lammps_speed_error.png and docs/lammps.md; suite: the whole measurement.
Only the driver imports LAMMPS (lazily), so everything else imports without it.
"""
