# The OctoMap as octomap_msgs/Octomap carries it, field for field (Debian 12
# has no octomap_msgs): `data` is octomap::OcTree::writeBinaryData()'s stream
# (binary = true, id "OcTree"), as octomap_msgs::binaryMapToMsg() writes it:
# read it back with octomap::OcTree tree(resolution); tree.readBinaryData(istream);
# a node built with octomap_msgs converts it by copying the fields.
std_msgs/Header header
bool binary            # true: the compact binary form (occupied / free only)
string id              # the tree's class, "OcTree"
float64 resolution     # leaf size, metres
int8[] data            # the serialised tree
