"""Core: constants, geometry, array types, validation, errors, atomic IO, pools.

Imports nothing else of the package.
"""
