# One anchor set trajset_node serves, in the actor frame (SPEC section 5).

# The set's artifact name and the sha256 of its float32 (K, num_steps, 2) C-order bytes.
string name
string sha256

# The serve keys answered with this set (scene types and speed clusters).
string[] serve_keys

# K anchors, K x num_steps x 2 float32, row-major (anchor, step, x/y), actor frame, metres;
# step t is at t * step_period after the state (t = 1..num_steps).
uint32 k
uint32 num_steps
builtin_interfaces/Duration step_period
float32[] xy
