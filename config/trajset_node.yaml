# Parameters of trajset_node (SPEC section 6). Every key is declared with a descriptor and
# validated at start; a bad value is refused with the parameter's name.
/**:
  ros__parameters:
    # manifest.json of a set folder written by `trajset build` (or the folder itself).
    manifest_path: ""
    # Scene classifier (SPEC section 3, the paper's Algorithm 1).
    classifier:
      search_radius_m: 5.0
      heading_threshold_deg: 10.0
      max_goal_distance_m: -1.0   # < 0: unbounded (the paper)
      dfs_roots: "source"         # "source" or "all_candidates"
    # Driving-area compliance pruning of the placed set.
    dac:
      enabled: true
      raster_resolution_m: 0.1
    # "map": anchors placed at the track's pose; "actor": anchors in the actor frame.
    output_frame: "map"
    markers:
      enabled: true
      max_anchors: 500
