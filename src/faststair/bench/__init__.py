"""The `faststair bench ...` commands: speed and memory, measured, never asserted in tests."""
