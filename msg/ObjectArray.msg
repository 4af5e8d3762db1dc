# Result of one input frame; published for every frame, also when empty. header = the input's header.
std_msgs/Header header
Table table
Object[] objects
# "ok", or why the result is empty ("empty input", "invalid input: ...", "no table: ...")
string status
