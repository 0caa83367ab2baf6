"""Distillation of a teacher VLM into a small student advisor (issue 12).

- `dataset`: the dataset on disk (DIR/manifest.jsonl of `DistillSample`s, DIR/images/*.png,
  DIR/dataset.json), read and written.
- `collect`: a dataset from simulator episodes (the real `vlm_social_nav` policy, its
  teacher wrapped by a recorder), from an advisor query log (`replay:` JSONL with images).
- `evaluate`: agreement of any VLM spec with a dataset's teacher answers.
- `features` (numpy): the student's inputs, the frame and the prompt as arrays.
- `weights` (numpy): the student's weights file and its torch-free inference.
- `model`, `train` (torch): the student net and its training (`vsn distill train`).

Imports point one way: distill -> sim / eval / policies / vlm / social -> types. Only `model` and
`train` import torch.
"""
