"""Generated code (output of ``python -m derive``; never edit by hand)."""
