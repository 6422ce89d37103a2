"""craft_ui: an open cable-routing workbench implementing CRAFT (two-gripper cable routing)."""

__version__ = "0.1.0"
