"""Figures and reports of scenario results."""
