"""Packaged YAML configs: configs/<group>/<option>.yaml."""
