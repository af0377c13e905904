"""Taichi kernels.  Importing this subpackage imports taichi (but starts nothing)."""
