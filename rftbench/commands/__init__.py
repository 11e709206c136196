"""CLI commands, one module each; every module defines ``register(subparsers)``.

Shared helpers for the command modules live in :mod:`rftbench.commands._common`.
"""
