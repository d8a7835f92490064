"""Garment simulation: procedural tops, Warp cloth solver, RGB-D camera, coverage, primitives."""
