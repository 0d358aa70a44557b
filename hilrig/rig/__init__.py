"""Meeting a real rig's bus: what must be true before the controller may arm on it."""
