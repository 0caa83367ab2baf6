"""Distillation of a teacher VLM into a small student advisor (issue 12).

- `dataset`: the dataset on disk (DIR/manifest.jsonl of `DistillSample`s, DIR/images/*.png,
  DIR/dataset.json), read and written.
- `collect`: a dataset from simulator episodes (the real `vlm_social_nav` policy, its
  teacher wrapped by a recorder), from an advisor query log (`replay:` JSONL with images).
- `evaluate`: agreement of any VLM spec with a dataset's teacher answers.

Imports point one way: distill -> sim / eval / policies / vlm / social -> types. Nothing here
imports torch at import time.
"""
