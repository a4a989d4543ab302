"""Thin command-line front ends: parse, check, build a frozen config, call the library."""
