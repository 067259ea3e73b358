"""Foundations every layer uses: strict typed configuration, input errors, atomic files, package data."""
