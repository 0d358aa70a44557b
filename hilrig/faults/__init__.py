"""Fault injection: scenario events carried out by the node that owns what they fault."""
