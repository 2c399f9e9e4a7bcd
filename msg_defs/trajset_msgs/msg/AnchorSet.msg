# One answer of trajset_node (SPEC section 6): the anchor set served for one focal-track state,
# placed at the track's pose and pruned for driving-area compliance (DAC).

# stamp: the input Odometry's stamp; frame_id: the output frame (the map frame, or the actor
# frame when output_frame is "actor").
std_msgs/Header header

# The track this answers (the input's child_frame_id).
string track_id

# Algorithm 1's tag: "intersection", "non_intersection" or "unknown".
string scene_type

# The cluster whose set was served, and that set's artifact name.
string cluster
string set_name

# Anchors in the served set before pruning.
uint32 k_total

# Each kept anchor's index in its set, ascending (M entries).
uint32[] anchor_ids

# Kept anchors, M x 60 x 2 float32, row-major (anchor, step, x/y), in header.frame_id.
uint32 num_steps
float32[] xy

# Share of the set kept by the DAC test (M / k_total; 1 when DAC is off).
float32 dac

# True when fewer than dac.min_kept anchors passed and the least-off-road ones were served.
bool dac_fallback
