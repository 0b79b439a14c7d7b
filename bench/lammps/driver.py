"""LAMMPS (PyPI wheel `lammps`, GRANULAR package) driven in-process: one scene = one LAMMPS instance.

`Scene` says what to build: dimension, box, walls, gravity, the contact (bench.lammps.contact) and the
particles' initial positions and velocities (mass 1, diameter 1, as in granpois). `Lammps(scene)`
builds it; `advance(t)` runs steps until the simulated time reaches t; `state()` returns (x, v) sorted
by atom id. Particles do not rotate: `fix nve` integrates x and v only (the torques of gran/hooke are
never applied), and the pair contact is smooth (gamma_t = 0, xmu = 0), as in granpois.

The wheel's shared library needs an MPI runtime (the `mpich` wheel's libmpi); load_lammps() preloads
it from this interpreter's prefix, so LD_LIBRARY_PATH is not needed.
"""

from __future__ import annotations

import ctypes
import dataclasses
import glob
import os
import sys

import numpy as np

from .contact import XMU, Contact


class LammpsMissing(ImportError):
    """The lammps module (or the MPI runtime its library needs) is not installed."""


def load_lammps():
    """The lammps module, with mpich's libmpi preloaded; LammpsMissing says why it cannot be had."""
    for lib in sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so.12*"))):
        try:
            ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
            break
        except OSError:
            continue
    try:
        import lammps
        lammps.lammps  # the class; a missing libmpi fails here or at construction
    except (ImportError, OSError, AttributeError) as exc:
        raise LammpsMissing(f"LAMMPS is not importable ({exc}); `make bench-lammps` installs it into .venv-lammps") from exc
    return lammps


def version() -> dict:
    """LAMMPS version (its date code and the wheel's version) and whether OPENMP is built in."""
    from importlib.metadata import version as dist_version

    lammps = load_lammps()
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        return {"lammps": lmp.version(), "wheel": dist_version("lammps"), "openmp": bool(lmp.has_package("OPENMP")),
                "granular": bool(lmp.has_package("GRANULAR"))}
    finally:
        lmp.close()


@dataclasses.dataclass(frozen=True)
class Scene:
    """A LAMMPS scene in granpois' units (d = m = 1). edges: box sides (x, y[, z]); walls_y: planes at
    y = 0 and y = edges[1] (else periodic); g: gravity along +x."""

    dim: int
    edges: tuple
    contact: Contact
    x: np.ndarray  # (N, dim)
    v: np.ndarray  # (N, dim)
    walls_y: bool = False
    g: float = 0.0
    threads: int = 1  # > 1: OPENMP styles (suffix omp) on this many threads

    @property
    def n(self) -> int:
        return len(self.x)


class Lammps:
    """One scene in one LAMMPS instance; close() frees it."""

    def __init__(self, scene: Scene):
        lammps = load_lammps()
        args = ["-log", "none", "-screen", "none", "-nocite"]
        if scene.threads > 1:
            args += ["-sf", "omp", "-pk", "omp", str(scene.threads)]
        self.scene = scene
        self.lmp = lammps.lammps(cmdargs=args)
        self.step_count = 0
        for line in self._script(scene):
            self.lmp.command(line)
        self._add_atoms(scene)
        self.lmp.command("run 0 post no")

    @staticmethod
    def _script(s: Scene) -> list[str]:
        c = s.contact
        lx, ly = float(s.edges[0]), float(s.edges[1])
        lz = float(s.edges[2]) if s.dim == 3 else 1.0
        zlo, zhi = (0.0, lz) if s.dim == 3 else (-0.5, 0.5)
        lines = ["units lj", f"dimension {s.dim}", "atom_style sphere",
                 f"boundary p {'f' if s.walls_y else 'p'} p", "atom_modify map array",
                 "comm_modify vel yes",
                 f"region box block 0 {lx!r} 0 {ly!r} {zlo!r} {zhi!r}", "create_box 1 box",
                 "neighbor 0.4 bin", "neigh_modify delay 0 every 1 check yes",
                 f"pair_style gran/hooke {c.kn_pair!r} 0.0 {c.gamma_n_pair!r} 0.0 0.0 0", "pair_coeff * *",
                 f"timestep {c.dt!r}", "fix integrate all nve"]
        if s.walls_y:
            lines.append(f"fix walls all wall/gran hooke {c.kn_wall!r} 0.0 {c.gamma_n_wall!r} {c.gamma_t_wall!r} "
                         f"{XMU!r} 1 yplane 0.0 {ly!r}")
        if s.g:
            lines.append(f"fix gravity all addforce {s.g!r} 0.0 0.0")
        if s.dim == 2:
            lines.append("fix planar all enforce2d")
        return lines

    def _add_atoms(self, s: Scene) -> None:
        n = s.n
        x = np.zeros((n, 3))
        v = np.zeros((n, 3))
        x[:, : s.dim], v[:, : s.dim] = s.x, s.v
        self.lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x.ravel().tolist(), v.ravel().tolist())
        self.lmp.command("set type 1 diameter 1.0")
        self.lmp.command("set type 1 mass 1.0")
        if self.lmp.get_natoms() != n:
            raise RuntimeError(f"LAMMPS placed {self.lmp.get_natoms()} of {n} atoms")

    @property
    def t(self) -> float:
        return self.step_count * self.scene.contact.dt

    def advance(self, t_end: float) -> None:
        """Run whole steps until the simulated time reaches t_end (never past it by a step)."""
        steps = int(round(t_end / self.scene.contact.dt)) - self.step_count
        if steps > 0:
            self.lmp.command(f"run {steps} pre no post no")
            self.step_count += steps
        if self.lmp.get_natoms() != self.scene.n:
            raise RuntimeError(f"LAMMPS lost atoms: {self.lmp.get_natoms()} of {self.scene.n} left at t = {self.t:g}")

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, v), each (N, dim), in atom-id order; x wrapped into [0, edge) along the periodic axes
        (LAMMPS wraps only when it rebuilds its neighbour lists)."""
        ids = np.asarray(self.lmp.numpy.extract_atom("id"))
        n = self.scene.n
        order = np.argsort(ids[:n])
        x = np.array(self.lmp.numpy.extract_atom("x"))[:n][order, : self.scene.dim]
        v = np.array(self.lmp.numpy.extract_atom("v"))[:n][order, : self.scene.dim]
        for axis in range(self.scene.dim):
            if not (axis == 1 and self.scene.walls_y):
                x[:, axis] %= self.scene.edges[axis]
        return x, v

    def close(self) -> None:
        self.lmp.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
