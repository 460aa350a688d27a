# A block vision sees on the elevated strip (vision/strip, srv/GetStrip.srv). World frame, metres.
string class_name          # the class vision reads; "" when no class fits its points (tilted, two touching)
string[] possible_classes  # class_name first, then every other class its points fit: more than one, not sure
geometry_msgs/Pose pose    # centre of the footprint, z at its resting height on the strip's top (class_name's
                           # body centre); orientation = yaw of the long side about world z
float64 fit_residual_m     # RMS residual of class_name's footprint fit (NaN without a class)
float64 confidence         # the detector's confidence in class_name; 0 when the cloud alone named it
string rule                # box, geometry, slot_class, unsure or unknown (docs/interface.md)
int8 nearest_slot          # the slot (0-based class index) nearest its centre
float64 offset_m           # distance (world xy) of its centre from that slot's centre
float64 offset_deg         # its yaw from the slot's (pi/2), modulo its class's symmetry (degrees)
bool fits_slot             # nearest_slot's class is among possible_classes and the points lie within its
                           # footprint at the slot's pose grown by 9 mm: nothing seen puts it off its slot
