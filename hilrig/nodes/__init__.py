"""The rig's CAN nodes, each run as its own OS process: plant, controller, logger."""
