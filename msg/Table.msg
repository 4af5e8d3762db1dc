# The table found in one input frame. All geometry in header.frame_id (the input cloud's frame).
std_msgs/Header header

# true when a table was found; false: every other field is zero / empty (but reason)
bool found

# Why found is false ("" when a table was found): the plane stage's reason, "no valid points" when no
# point reached it
string reason

# Plane a*x + b*y + c*z + d = 0, (a, b, c) a unit normal pointing up (towards the sensor side)
float64[4] coefficients

# Table frame in the cloud frame: origin at the hull centroid, z = plane normal (up), x = long side
geometry_msgs/Pose pose

# Convex hull of the table, on the plane, counter-clockwise seen from above (meters, cloud frame)
geometry_msgs/Polygon convex_hull

# Extent of the hull along the table frame's x and y (meters)
float64 size_x
float64 size_y

# The axis the plane normal was checked against (unit vector, cloud frame) and where it came from:
# "estimated", "fixed" or "prior (no estimate)"
geometry_msgs/Vector3 axis_used
string axis_source

# Number of RANSAC inliers of the plane (points of the downsampled cloud)
uint32 inlier_count

# The table as a thin box for planning (BOX x y z = size_x, size_y, thickness), its top face on the
# plane; type 0 when there is no hull
shape_msgs/SolidPrimitive primitive
geometry_msgs/Pose primitive_pose
