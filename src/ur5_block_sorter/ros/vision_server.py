"""The vision node's server (scripts/vision_node is its wiring): vision over the vision
pipeline, vision/strip over vision.strip (the same frames, detector and checks), the camera frames it waits for (subscribed only while a request waits, by default),
the camera's calibration (its camera_info, always subscribed) and the debug image drawn after
each answer. Which image goes with which cloud is a plain function here (frame_pair), which
intrinsics go with the image camera_model.intrinsics_for_image, both tested without a master;
the answer's message is built by ros.messages.blocks_response."""
from __future__ import annotations

import queue
import threading
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from visualization_msgs.msg import MarkerArray

from ur5_block_sorter.params import read_all
from ur5_block_sorter.camera_model import Intrinsics, intrinsics_for_image
from ur5_block_sorter.client import places
from ur5_block_sorter.ros import frame_decode, names, viz_msgs
from ur5_block_sorter.ros.node_params import VISION_MAX_TIMEOUT_S, VISION_PARAMS
from ur5_block_sorter.ros.messages import blocks_response, intrinsics_from_camera_info, strip_response
from ur5_block_sorter.srv import GetBlocks, GetBlocksResponse, GetStrip, GetStripResponse
from ur5_block_sorter.vision import cloud as cloud_mod
from ur5_block_sorter.vision import debug_draw, fusion, markers, strip
from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline

RECV_BUFFER_BYTES = 2 ** 20
#: ~timeout_s at most (s): a request waits this long for its frames, holding the node.
MAX_TIMEOUT_S = VISION_MAX_TIMEOUT_S
#: The longest wait (s) for a first camera_info after the first frame, while its topic has a
#: publisher: a camera sends it with each frame, the simulation just after the cloud.
FIRST_INFO_WAIT_S = 1.0


def frames_after(images: Sequence, cloud, stamp) -> tuple[list, object | None]:
    """The images and the cloud (messages with header.stamp) stamped after `stamp`."""
    fresh_cloud = cloud if cloud is not None and cloud.header.stamp > stamp else None
    return [m for m in images if m.header.stamp > stamp], fresh_cloud


def frame_pair(images: Sequence, cloud):
    """(image, cloud) to serve from fresh images and a fresh cloud: the image of the cloud's
    stamp when there is one, else the latest image; None while either is missing."""
    if cloud is None or not images:
        return None
    same = [m for m in images if m.header.stamp == cloud.header.stamp]
    return (same or images)[-1], cloud


class FrameBuffer:
    """The latest image and cloud messages, and a condition to wait for newer ones; the
    camera's latest calibration.

    Lazy (the default), it subscribes to the camera only while a request waits for its frame
    (`attach` / `detach`): a camera that renders or sends only while someone listens (the
    simulation, a ZED driver) then spends nothing between requests and nothing while the
    pipeline runs. Otherwise it stays subscribed from the start. The camera_info topic (small,
    and no reason for the simulation to render) is subscribed from the start: `info` is the
    latest as camera_model.Intrinsics, or the reason it was refused (str), or None before any."""

    def __init__(self, image_topic: str, cloud_topic: str, timeout_s: float, lazy: bool = True,
                 info_topic: str | None = None) -> None:
        self.image_topic, self.cloud_topic, self.info_topic = image_topic, cloud_topic, info_topic
        self.timeout_s = timeout_s  # the callers' wait for a frame, for the messages
        self.lazy = lazy
        self._cond = threading.Condition()
        self.images: list[Image] = []
        self.cloud: PointCloud2 | None = None
        self.info: Intrinsics | str | None = None
        self._first_info_waited = False
        self._subscribers: list[rospy.Subscriber] = []
        self._detaching: threading.Thread | None = None
        self._info_subscriber = (rospy.Subscriber(info_topic, CameraInfo, self.on_info, queue_size=1)
                                 if info_topic else None)
        if not lazy:
            self.attach()

    def attach(self) -> None:
        """Subscribe to the image and the cloud (no-op when subscribed)."""
        if self._detaching is not None:  # the last request's unsubscribing must be over
            self._detaching.join()
            self._detaching = None
        if not self._subscribers:
            # rospy reads a socket buff_size bytes at a time, allocating that much per read: a
            # 64 MB buffer took a 15 MB cloud 55 ms from publisher to callback, 1 MB about 30.
            self._subscribers = [
                rospy.Subscriber(self.image_topic, Image, self.on_image, queue_size=2, buff_size=RECV_BUFFER_BYTES),
                rospy.Subscriber(self.cloud_topic, PointCloud2, self.on_cloud, queue_size=2,
                                 buff_size=RECV_BUFFER_BYTES)]

    def detach(self) -> None:
        """Unsubscribe, when lazy (a frame in flight is then dropped by rospy). The unregistering
        (a call to the master and the closing of two connections, 20-30 ms) runs in a thread of
        its own, so that the request goes on at once; the next attach waits for it."""
        if self.lazy and self._subscribers:
            subscribers, self._subscribers = self._subscribers, []
            self._detaching = threading.Thread(target=lambda: [sub.unregister() for sub in subscribers],
                                               name="camera_detach", daemon=True)
            self._detaching.start()

    def on_image(self, msg: Image) -> None:
        with self._cond:
            self.images = (self.images + [msg])[-4:]
            self._cond.notify_all()

    def on_cloud(self, msg: PointCloud2) -> None:
        with self._cond:
            self.cloud = msg
            self._cond.notify_all()

    def on_info(self, msg: CameraInfo) -> None:
        try:
            info: Intrinsics | str = intrinsics_from_camera_info(msg)
        except ValueError as exc:
            info = str(exc)
        with self._cond:
            self.info = info
            self._cond.notify_all()

    def latest_info(self, deadline: float) -> Intrinsics | str | None:
        """The latest camera_info (as `info`). Before the first one, while the topic has a
        publisher, waits for it once, until `deadline` and at most FIRST_INFO_WAIT_S (the
        camera sends it with its frame, the simulation just after the cloud); a camera that
        publishes none costs no wait."""
        with self._cond:
            if self.info is not None or self._first_info_waited or self._info_subscriber is None:
                return self.info
            if self._info_subscriber.get_num_connections() == 0:
                return None
            self._first_info_waited = True
        return self._wait_for(lambda: self.info, min(deadline, time.monotonic() + FIRST_INFO_WAIT_S))

    def _fresh(self, stamp: rospy.Time) -> tuple[list[Image], PointCloud2 | None]:
        """The images and the cloud stamped after `stamp` (call with the condition held)."""
        return frames_after(self.images, self.cloud, stamp)

    def _wait_for(self, ready, deadline: float):
        """The first value of ready() that is not None (called with the condition held), or
        None at `deadline` (time.monotonic())."""
        with self._cond:
            while (value := ready()) is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))
            return value

    def wait_image_after(self, stamp: rospy.Time, deadline: float) -> Image | None:
        """The first image stamped after `stamp`, or None when none came by `deadline` (the
        caller's wait_after then says what is missing)."""
        return self._wait_for(lambda: next(iter(self._fresh(stamp)[0]), None), deadline)

    def wait_after(self, stamp: rospy.Time, deadline: float) -> tuple[Image, PointCloud2]:
        """An (image, cloud) pair both stamped after `stamp` (the image of the cloud's stamp
        when there is one); rospy.ServiceException naming what did not come by `deadline`."""
        found = self._wait_for(lambda: frame_pair(*self._fresh(stamp)), deadline)
        if found is not None:
            return found
        with self._cond:
            images, cloud = self._fresh(stamp)
        missing = [what for what, ok in ((f"camera image on {self.image_topic}", images),
                                         (f"point cloud on {self.cloud_topic}", cloud)) if not ok]
        raise rospy.ServiceException(f"no {' and no '.join(missing)} stamped after the request "
                                     f"(t = {stamp.to_sec():.3f} s) within {self.timeout_s:.1f} s")


class VisionServer:
    """The vision service over the vision pipeline (rospy must be initialised); its private
    parameters are ros.node_params.VISION_PARAMS (docs/nodes.md). A bad parameter raises ValueError."""

    def __init__(self) -> None:
        # checked before any work (ros.node_params): no value may make a request wait without end
        p = read_all(VISION_PARAMS, rospy.get_param)
        self.timeout_s = p["timeout_s"]
        method = p["method"]
        config = PipelineConfig(
            method=method,
            cloud=cloud_mod.CloudConfig(median_px=p["median_px"]),
            fusion=fusion.FusionConfig(confidence_threshold=p["confidence_threshold"]))
        self.debug_dir = p["debug_dir"]
        if self.debug_dir:
            Path(self.debug_dir).mkdir(parents=True, exist_ok=True)
        self.publish_debug = p["publish_debug"]
        weights = p["weights"] or None
        # The detector's second stage (the box classifier); ~use_classifier false: the network alone.
        classifier = None
        if p["use_classifier"]:
            from ur5_block_sorter.detector.classifier import DEFAULT_CLASSIFIER_WEIGHTS
            classifier = p["classifier_weights"] or DEFAULT_CLASSIFIER_WEIGHTS
        threads = p["detector_threads"]
        self.detector_error = ""
        detector = None
        try:
            from ur5_block_sorter.detector import Detector
            detector = Detector(weights_path=weights, classifier_path=classifier,
                                num_threads=threads)
            detector.predict(np.zeros((720, 1280, 3), np.uint8))  # warm-up: the first run is slow
        except Exception as exc:  # the node keeps serving and says why each call fails
            self.detector_error = f"detector not available ({type(exc).__name__}: {exc})"
            rospy.logerr("vision_node: %s", self.detector_error)
        self.pipeline = VisionPipeline(detector, config) if detector is not None else None
        self.method = method
        self.buffer = FrameBuffer(rospy.resolve_name(p["image_topic"]), rospy.resolve_name(p["cloud_topic"]),
                                  self.timeout_s, lazy=p["lazy_camera"],
                                  info_topic=rospy.resolve_name(p["camera_info_topic"]))
        self._intrinsics_used: tuple[Intrinsics, bool] | None = None
        self.request_count = 0
        self.lock = threading.Lock()
        self.debug_pub = rospy.Publisher(names.VISION_DEBUG_IMAGE, Image, queue_size=1, latch=True)
        self.debug_jobs: "queue.Queue[tuple]" = queue.Queue(maxsize=1)
        # what a viewer draws: the last answers' shapes beside the places that do not change
        self.markers_pub = (rospy.Publisher(names.VISION_MARKERS, MarkerArray, queue_size=2, latch=True)
                            if p["publish_markers"] else None)
        self._place_shapes = markers.place_shapes(places.LOOK_SPOTS_XY_M)
        self._answer_shapes: dict[str, list[markers.Shape]] = {"blocks": [], "strip": []}
        self._publish_markers(rospy.get_rostime())
        threading.Thread(target=self._debug_loop, name="vision_debug", daemon=True).start()
        self.service = rospy.Service(names.VISION, GetBlocks, self.handle)
        self.strip_service = rospy.Service(names.VISION_STRIP, GetStrip, self.handle_strip)
        rospy.on_shutdown(self.shutdown)
        rospy.loginfo("vision_node: %s ready (method %s, image %s, cloud %s, camera_info %s)",
                      self.service.resolved_name, method, self.buffer.image_topic, self.buffer.cloud_topic,
                      self.buffer.info_topic)

    def shutdown(self) -> None:
        if self.pipeline is not None:
            self.pipeline.close()

    def handle(self, _req) -> GetBlocksResponse:
        with self.lock:  # one request at a time: the pipeline and the detector are not re-entrant
            return self._handle()

    def handle_strip(self, _req) -> GetStripResponse:
        with self.lock:  # the strip's request shares the pipeline's detector
            return self._handle_strip()

    def _frame(self) -> tuple:
        """(rgb, points, intrinsics, assumed, detection job or None, image message, wall time of
        the request, wall time the frames came): a frame stamped after the request, its
        detection started on the image as soon as the image came; rospy.ServiceException
        saying why when there is none or it cannot be served."""
        t_wall = time.perf_counter()
        requested = rospy.get_rostime()
        if self.pipeline is None:
            raise rospy.ServiceException(self.detector_error)
        deadline = time.monotonic() + self.timeout_s
        self.buffer.attach()
        try:
            # The image comes some 50 ms before the cloud (a fifth of its size): the detector
            # starts on it while the cloud is still on its way.
            early = self.buffer.wait_image_after(requested, deadline)
            job = self.pipeline.start_detection(frame_decode.image_to_rgb(early)) if early is not None else None
            image_msg, cloud_msg = self.buffer.wait_after(requested, deadline)
        except ValueError as exc:
            raise self._bad_camera_data(exc) from None
        finally:
            self.buffer.detach()
        t_frames = time.perf_counter()
        if image_msg is not early:   # the cloud belongs to a later image
            job = None
        try:
            rgb = job.image_rgb if job is not None else frame_decode.image_to_rgb(image_msg)
            points = frame_decode.cloud_to_xyz(cloud_msg)
            cloud_mod.check_cloud(points, rgb.shape[1], rgb.shape[0])
        except ValueError as exc:
            raise self._bad_camera_data(exc) from None
        intrinsics, assumed = self._intrinsics(rgb.shape[1], rgb.shape[0], deadline)
        return rgb, points, intrinsics, assumed, job, image_msg, t_wall, t_frames

    def _handle_strip(self) -> GetStripResponse:
        rgb, points, intrinsics, _, job, image_msg, t_wall, t_frames = self._frame()
        try:
            result = strip.read_strip(self.pipeline, rgb, points, intrinsics, detection=job)
        except ValueError as exc:
            rospy.logwarn("vision_node: strip: %s", exc)
            raise rospy.ServiceException(str(exc)) from None
        rospy.loginfo("vision_node: strip: %d of %d slots occupied, %d block(s) off the slots, %.0f ms "
                      "(frames_wait_ms %.0f, %s)", sum(b is not None for b in result.slots), len(result.slots),
                      len(result.off_slot), 1e3 * (time.perf_counter() - t_wall), 1e3 * (t_frames - t_wall),
                      ", ".join(f"{k} {v:.0f}" for k, v in result.timings_ms.items()))
        response = strip_response(result)
        self._publish_markers(image_msg.header.stamp, "strip", markers.strip_shapes, result)
        return response

    def _handle(self) -> GetBlocksResponse:
        rgb, points, intrinsics, assumed, job, image_msg, t_wall, t_frames = self._frame()
        try:
            result = self.pipeline.process(rgb, points, intrinsics, detection=job)
        except ValueError as exc:
            rospy.logwarn("vision_node: %s", exc)
            raise rospy.ServiceException(str(exc)) from None
        response = blocks_response(result)
        self._publish_markers(image_msg.header.stamp, "blocks", markers.block_shapes, result)
        self.request_count += 1
        rospy.loginfo("vision_node: %d block(s) (%s), finished=%s, %.0f ms (frames_wait_ms %.0f, %s); intrinsics %s",
                      len(result.blocks), result.rule, result.finished, 1e3 * (time.perf_counter() - t_wall),
                      1e3 * (t_frames - t_wall), ", ".join(f"{k} {v:.0f}" for k, v in result.timings_ms.items()),
                      "SPEC's ZED (assumed)" if assumed else f"from {self._info_source}")
        if self.publish_debug or self.debug_dir:
            try:  # drawn by the debug thread, after the answer; only the latest request is kept
                self.debug_jobs.get_nowait()
            except queue.Empty:
                pass
            try:
                self.debug_jobs.put_nowait((rgb, result, intrinsics, image_msg.header, self.request_count))
            except queue.Full:
                pass
        return response

    def _publish_markers(self, stamp, answer: str | None = None, shapes_of=None, result=None) -> None:
        """vision/markers: the shapes of this answer (`answer` "blocks" or "strip": shapes_of(result))
        with those of the other service's last answer and the places, replacing all that was
        drawn before. A few dozen small markers, built and sent in about a millisecond: they go
        out with the answer."""
        if self.markers_pub is None:
            return
        try:
            if answer is not None:
                self._answer_shapes[answer] = shapes_of(result)
            shapes = self._place_shapes + self._answer_shapes["blocks"] + self._answer_shapes["strip"]
            self.markers_pub.publish(viz_msgs.marker_array(shapes, stamp))
        except Exception as exc:  # a viewer's markers must never fail a call
            rospy.logwarn("vision_node: markers not published: %s", exc)

    @property
    def _info_source(self) -> str:
        return f"camera_info on {self.buffer.info_topic}"

    def _intrinsics(self, width: int, height: int, deadline: float) -> tuple[Intrinsics, bool]:
        """(intrinsics, assumed) of an image width x height (camera_model.intrinsics_for_image):
        the latest camera_info of the image's size; SPEC's ZED camera, said once in the log, when
        the camera never sent one; a ServiceException naming the field, value and expected
        for one that is refused or of another size."""
        source = self._info_source
        try:
            intrinsics, assumed = intrinsics_for_image(self.buffer.latest_info(deadline), width, height, source)
        except ValueError as exc:
            raise self._bad_camera_data(exc) from None
        if assumed:
            rospy.logwarn_once("vision_node: no %s received: SPEC's ZED intrinsics assumed (%s)", source,
                               _describe(intrinsics))
        elif (intrinsics, assumed) != self._intrinsics_used:   # the first, and each change
            rospy.loginfo("vision_node: intrinsics from %s: %s", source, _describe(intrinsics))
        self._intrinsics_used = (intrinsics, assumed)
        return intrinsics, assumed

    @staticmethod
    def _bad_camera_data(exc: ValueError) -> rospy.ServiceException:
        rospy.logwarn("vision_node: bad camera data: %s", exc)
        return rospy.ServiceException(f"bad camera data: {exc}")

    def _debug_loop(self) -> None:
        while not rospy.is_shutdown():
            try:
                job = self.debug_jobs.get(timeout=0.5)
            except queue.Empty:
                continue
            self._debug(*job)

    def _debug(self, rgb: np.ndarray, result, intrinsics: Intrinsics, header, count: int) -> None:
        try:
            img = debug_draw.annotate(rgb, result, intrinsics)
            if self.publish_debug:
                msg = Image()
                msg.header = header
                msg.height, msg.width = img.shape[:2]
                msg.encoding, msg.step = "rgb8", img.shape[1] * 3
                msg.data = img.tobytes()
                self.debug_pub.publish(msg)
            if self.debug_dir:
                stem = Path(self.debug_dir) / f"vision_{count:04d}"
                debug_draw.save_png(img, f"{stem}_image.png")
                debug_draw.save_slice_plot(result, f"{stem}_slice.png")
        except Exception as exc:  # a debug picture must never fail a call
            rospy.logwarn("vision_node: debug output failed: %s", exc)


def _describe(intrinsics: Intrinsics) -> str:
    k = intrinsics
    return f"{k.width} x {k.height}, fx {k.fx:.2f}, fy {k.fy:.2f}, cx {k.cx:.2f}, cy {k.cy:.2f} px"
