"""Examples: each one an importable run(...) that the tests call (tests/test_examples.py)."""
