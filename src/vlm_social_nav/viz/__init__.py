"""Looking at episodes: `rerun_log` writes a Rerun recording (.rrd) of an episode or a bag
replay (the optional `viz` extra, rerun-sdk)."""
