"""hilrig: a hardware-in-the-loop test rig for yaw controllers over CAN."""

__version__ = "0.1.0"
