"""Numerical machinery: time stepping (IDA driver) and discretisation helpers."""
