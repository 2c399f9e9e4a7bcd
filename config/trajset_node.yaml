# Parameters of trajset_node (SPEC section 6; docs/node.md). Every key is declared with a
# descriptor (read-only: restart the node to change one) and validated at start; a bad value
# is refused with the parameter's name and the node does not start.
/**:
  ros__parameters:
    # manifest.json of a set folder written by `trajset build` (or the folder itself). Required.
    manifest_path: ""
    # Frame id the focal-track poses must carry (the AV2 city frame); others are rejected.
    map_frame: "map"
    # Scene classifier (SPEC section 3, the paper's Algorithm 1).
    classifier:
      search_radius_m: 5.0          # > 0
      heading_threshold_deg: 10.0   # (0, 180]
      max_goal_distance_m: -1.0     # fixed cap on the goal search's travelled length; < 0: none
      dfs_roots: "source"           # "source" or "all_candidates" (the paper's text)
      goal_horizon_s: 6.0           # goal lanes within speed * horizon + goal_margin_m of travel
                                    # (SPEC 3 default); < 0: unbounded (the paper's text)
      goal_margin_m: 10.0           # >= 0
      tag_rule: "any"               # "any" goal lane in an intersection, or the "first" one
    # Driving-area compliance pruning of the placed set (raster built once per map).
    dac:
      enabled: true
      raster_resolution_m: 0.1      # (0, 5]
      margin_m: 1.0                 # [0, 10]: a point this close to the drivable area is inside
      min_kept: 100                 # fewer inside: the 100 least off-road, dac_fallback; 0: strict
      off_road_unpruned: true       # agent off the drivable area: every anchor, never pruned
      own_radius_m: 0.0             # [0, 50]: anchors staying this close to the agent are kept
    # "map": anchors placed at the track's pose (frame map_frame);
    # "actor": anchors as stored, in the track's frame (frame id = the track id).
    output_frame: "map"
    markers:
      enabled: true                 # built and published only while someone subscribes
      max_anchors: 50               # the set's first (kept) anchors drawn, >= 1
    diagnostics_period_s: 1.0       # > 0
    latency_window: 2000            # answers covered by the latency percentiles, >= 10
    input_depth: 1000               # DDS history of ~/input/focal_track, tracks waiting, >= 1
    executor_threads: 1             # 1: lowest latency; >= 2: a new map builds while answering
    kernel_threads: 2               # [1, 16]: the DAC pass and the cloud filling split over this many threads
    output_depth: 10                # queue depth of the outputs, >= 1
