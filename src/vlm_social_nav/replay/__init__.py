"""Running the perception and the VLM pipeline on recorded data: videos and ROS bags.

`video` reads and writes frames, `annotate` draws detections and advice on them, `footage`
is the timeline of `vsn ask --video`, `bag` the per-tick replay of `vsn replay-bag`.
"""
