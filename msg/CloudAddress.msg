# Debug (~debug_addresses: true): the in-memory address of a cloud a stage received or published,
# to prove zero-copy transport inside one nodelet manager. header = the cloud's header.
std_msgs/Header header
# "input" or "output"
string direction
# address of the pcl::PointCloud object (0 for a cloud that arrived serialized and has not been converted yet;
# a cloud from another process is usually decoded as it is read, so it has its own address)
uint64 cloud_address
# true when the cloud arrived serialized (from another process, or read from a file), false when it is
# the very object another nodelet of this manager published
bool serialized
