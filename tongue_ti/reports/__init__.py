"""Figures (matplotlib) and the report pages (parameterized notebooks rendered to HTML).
"""
