"""Example third-party granpetsc closure plugin (entry point ``granpetsc.closures: example_dilute``)."""

from .dilute import DiluteBoltzmann

__all__ = ["DiluteBoltzmann"]
