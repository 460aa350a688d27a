# The classes one block may be of, e.g. ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"]: the first is the class
# vision gives it (GetBlocks.blocks_id), the others are those its point cloud cannot rule out.
string[] names
