"""Campaigns: many offline runs of one scenario, over controllers and drawn or gridded inputs."""
