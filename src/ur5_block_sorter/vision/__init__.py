"""Vision (report section 1): detector boxes + the ZED's organised cloud -> well-detected blocks.

    from ur5_block_sorter.vision.pipeline import VisionPipeline, PipelineConfig
    pipe = VisionPipeline(detector, PipelineConfig(method="fit"))   # or method="report"
    result = pipe.process(rgb, points_cam, intrinsics)   # camera_model.Intrinsics of the image
    result.blocks     # [BlockEstimate(class_name, position_m (world, body centre), yaw_rad, ...)]
    result.finished   # True when the slice holds no block

Modules (no rospy; scripts/vision_node wires them to /vision):
- cloud: table region of the image, depth median, camera -> world, the slice and object points;
- clustering: DBSCAN in the table plane;
- vertices: the report's rightmost-vertex method (sides, centre = midpoint of AB, yaw, accuracy);
- footprint_fit: the class's rectangle fitted to all of a block's points (the default estimator);
- fusion: boxes to 3D through the cloud, the matching rule, well-detected list, special cases;
- pipeline: one request, the detector in its own thread;
- messages: sensor_msgs Image / PointCloud2 to numpy; debug_draw: the debug image and slice plot;
- synthetic: ray-cast clouds of boxes and perfect detectors, for tests and benchmarks.
"""
