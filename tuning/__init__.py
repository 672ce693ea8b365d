"""Packaged Optuna search spaces: tuning/<name>.yaml."""
