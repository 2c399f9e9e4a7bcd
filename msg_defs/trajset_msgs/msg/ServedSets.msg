# The sets trajset_node serves (latched ~/output/sets; republished when a new manifest is in force).

# stamp: when the manifest came into force; frame_id: "" (each set is in its actor frame).
std_msgs/Header header

# The manifest the sets were loaded from.
string manifest_path

ServedSet[] sets
