"""`objnav scene check | generate`."""

from objnav.cli.sim import register_scene as register

__all__ = ["register"]
