"""granpois: event-driven simulation of granular Poiseuille flow of inelastic hard disks and spheres."""

__version__ = "0.1.0"
