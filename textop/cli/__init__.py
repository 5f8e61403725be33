"""Command line: argument parsing only; every command calls a function of the package."""
