"""Built-in material data files (see materials.toml for sources)."""
