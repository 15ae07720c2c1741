"""Reference formulations kept only to benchmark against (not used by the package itself)."""
