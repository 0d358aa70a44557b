"""A rig run as a whole: the supervisor that starts the node processes, and the results it merges."""
