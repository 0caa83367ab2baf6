"""Behaviour cloning (the paper's BC baseline): a human-like expert, demonstrations recorded as
rosbag2 bags, an MLP from a downsampled scan and the goal to (v, w), and its training."""
