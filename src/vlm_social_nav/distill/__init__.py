"""Distillation of a teacher VLM into a small student image model (issue 12)."""
