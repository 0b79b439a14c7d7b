"""Files of a run directory: `h5md` (frames and observables in run.h5), `checkpoint` (atomic full-state
snapshots), `rundir` (layout, config.toml, log.txt). h5py is imported here, never by the CLI at start-up."""

STRESS_OBSERVABLE = "collisional_stress"  # run.h5 observable (stress_bins, 3): cumulative xx, xy, yy (engine/codes.py)
FLUSH_BYTES = 32 * 2**20  # frames a run holds in memory at most (io.h5md.FrameBuffer; a frame of N = 123759 spheres is 7.1 MiB)
