# One answer of trajset_node (SPEC section 6): the anchor set served for one focal-track state,
# placed at the track's pose and pruned for driving-area compliance (DAC).

# stamp: the input Odometry's stamp; frame_id: the output frame (the map frame, or the actor
# frame when output_frame is "actor").
std_msgs/Header header

# Scene types (scene_type_id): Algorithm 1's tag.
uint8 SCENE_UNKNOWN=0
uint8 SCENE_INTERSECTION=1
uint8 SCENE_NON_INTERSECTION=2

# The cases of the pruning rule (dac_mode; "" when the input was rejected).
string DAC_MODE_OFF="off"
string DAC_MODE_STRICT="strict"
string DAC_MODE_MARGIN="margin"
string DAC_MODE_OWN_REGION="own_region"
string DAC_MODE_OFF_ROAD_UNPRUNED="off_road_unpruned"
string DAC_MODE_FALLBACK="fallback"

# The unit of xy.
string XY_UNIT="m"

# False for a rejected input (no anchors; reason names the cause).
bool valid
string reason

# The track this answers (the input's child_frame_id).
string track_id

# Algorithm 1's tag: "intersection", "non_intersection" or "unknown", and its SCENE_* id.
string scene_type
uint8 scene_type_id

# The cluster whose set was served, and that set's artifact name.
string cluster
string set_name

# Anchors in the served set before pruning.
uint32 k_total

# Each kept anchor's index in its set, ascending (M entries).
uint32[] anchor_ids

# Kept anchors, M x num_steps x 2 float32, row-major (anchor, step, x/y), in header.frame_id,
# in xy_unit (XY_UNIT, metres); step t is at t * step_period after the stamp (t = 1..num_steps).
uint32 num_steps
builtin_interfaces/Duration step_period
string xy_unit
float32[] xy

# Share of the set kept by the DAC test (M / k_total; 1 when DAC is off).
float32 dac

# True when fewer than dac.min_kept anchors passed and the least-off-road ones were served.
bool dac_fallback

# The case of the pruning rule that applied (DAC_MODE_*; "" when rejected).
string dac_mode
