# One object on the table. Geometry in the input cloud's frame unless said otherwise.

# 1..N, also its value in the ~labels cloud
uint32 label

# Mean of the object's points (meters), with the input's header
geometry_msgs/Point centroid
geometry_msgs/PointStamped centroid_stamped

# Oriented bounding box: center and orientation (box z = table normal), size along the box axes (meters)
geometry_msgs/Pose box_pose
geometry_msgs/Vector3 box_dimensions

# Axis-aligned box in the table frame (z up, meters); its bottom reaches the table when the object stands on it
geometry_msgs/Point aabb_min
geometry_msgs/Point aabb_max

# Number of full-resolution points
uint32 point_count

# The surface it stands on: index into ObjectArray.surfaces (0 = the table; more with the plane
# step's max_surfaces > 1). box_pose, aabb_min/max and the primitive refer to that surface's plane
uint32 surface

# Mean color (has_color) and mean intensity (has_intensity) of the points
bool has_color
std_msgs/ColorRGBA color
bool has_intensity
float32 intensity

# Indices of the object's points in the input cloud (full resolution when the stage had it)
int32[] indices

# Stable id (>= 1): the same from frame to frame while the object stays (~track_ids; 0 when off),
# and the number of frames it has been seen in (1 in its first)
uint32 id
uint32 age

# Collision shape (~primitives; type 0 and no dimensions when off): BOX (dimensions x y z) or
# CYLINDER (dimensions height, radius; axis = primitive_pose's z = the table normal), whichever
# fits the object's outline better; primitive_residual is that fit's RMS distance (m)
shape_msgs/SolidPrimitive primitive
geometry_msgs/Pose primitive_pose
float32 primitive_residual

# Triangle mesh of the object's full-resolution points (~meshes; empty when off), cloud frame
shape_msgs/Mesh mesh
