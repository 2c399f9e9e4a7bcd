# One answer of trajset_node, compact (SPEC section 6): which served set, which of its anchors
# are kept, and the pose they are placed at. The set's anchors themselves (actor frame) are on
# the latched ~/output/sets (ServedSets), once per manifest; a consumer places them with
# X = cos(yaw) * lx - sin(yaw) * ly + x, Y = sin(yaw) * lx + cos(yaw) * ly + y (float64 per point,
# stored as float32), or scores them in the actor frame directly.

uint8 SCENE_UNKNOWN=0
uint8 SCENE_INTERSECTION=1
uint8 SCENE_NON_INTERSECTION=2

# stamp: the input Odometry's stamp; frame_id: the map frame (the frame of pose).
std_msgs/Header header

# False for a rejected input (no anchors; reason names the cause).
bool valid
string reason

# The track this answers (the input's child_frame_id).
string track_id

# Algorithm 1's tag and its SCENE_* id.
string scene_type
uint8 scene_type_id

# The cluster whose set was served, that set's name and sha256 (as listed on ~/output/sets).
string cluster
string set_name
string set_sha256

# The agent's pose in header.frame_id (x, y in metres, theta = yaw in radians, float64).
geometry_msgs/Pose2D pose

# Anchors in the served set before pruning, and each kept anchor's index in it, ascending.
uint32 k_total
uint32[] anchor_ids

# Share of the set kept by the DAC test, and the case of the pruning rule (AnchorSet.DAC_MODE_*).
float32 dac
string dac_mode

# The output frame of the node's AnchorSet for this answer: true when its xy are placed at pose
# (output_frame map), false when they are in the actor frame.
bool placed
