"""Hopper design from a shear study: Jenike's method (:mod:`adhesio.design.jenike`)."""
