"""Reports: figures (matplotlib) and tables."""
