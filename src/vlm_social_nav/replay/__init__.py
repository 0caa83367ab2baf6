"""Running the perception and the VLM pipeline on recorded data: images, videos and ROS bags.

`video` reads and writes frames, `annotate` draws detections and advice on them, `detect` runs
a detector over a file (`vsn detect`), `footage` is the timeline of `vsn ask --video`, `bag`
the per-tick policy replay of `vsn replay-bag`.
"""
