"""Pydantic models for every message that crosses a process boundary."""
