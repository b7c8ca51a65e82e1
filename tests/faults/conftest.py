"""The fault tests use the paper-case fixtures of tests/conftest.py."""
