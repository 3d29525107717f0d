"""Exact solutions of MODEL.md section 5, and helpers to measure errors against them."""
