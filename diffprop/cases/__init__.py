"""Built-in case files (``<name>.toml`` with their tables) shipped inside the package."""
