# One slot of the elevated strip (vision/strip, srv/GetStrip.srv).
string expected_class      # the class this slot is for (slot k: block_classes.CLASS_NAMES[k])
bool occupied              # a block stands on it: its centre within 30 mm of the slot's
StripBlock block           # that block (empty fields when not occupied)
