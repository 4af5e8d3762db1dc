# Result of one input frame; published for every frame, also when empty. header = the input's header.
std_msgs/Header header
Table table
# Every horizontal surface found, the table first (surfaces[0] == table; empty without a table).
# More than one with the plane step's max_surfaces > 1 (a side table, a shelf, a box lid with
# something on it); Object.surface indexes this list
Table[] surfaces
Object[] objects
# "ok", or why the result is empty ("empty input", "invalid input: ...", "no table: ...")
string status
