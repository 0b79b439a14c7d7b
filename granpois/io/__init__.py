"""Files of a run directory: `h5md` (frames and observables in run.h5), `checkpoint` (atomic full-state
snapshots), `rundir` (layout, config.toml, log.txt). h5py is imported here, never by the CLI at start-up."""
