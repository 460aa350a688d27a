// The pick-and-place planner of planner.hpp: the Planner that composes the plan's steps and
// its retries (more lean, a strip lean, the circle route instead of the polar one, an
// off-centre grasp), tracks each segment with the closed-loop kinematics, moves the gripper,
// goes home where the start cannot rise straight, and keeps to the wall-time budget; and
// planPickAndPlace, which checks the request first. What it composes lives beside it:
// planner_route (the TCP's path: circle, lines, polar route, the transfer's choices),
// planner_clearance (leans, grasp heights, gripper and forearm vs strip and wall),
// planner_timing (corner blends, time-optimal timing, output sampling), all on the fine path
// of planner_fine_path.hpp.
#include "ur5_block_sorter/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <sstream>

#include "ur5_block_sorter/block_catalogue.hpp"
#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/world_frames.hpp"
#include "planner_clearance.hpp"
#include "planner_fine_path.hpp"
#include "planner_route.hpp"
#include "planner_timing.hpp"

namespace ur5 {

const char* const kSegmentNames[static_cast<int>(Segment::kCount)] = {
    "up_to_std", "to_circle", "circle", "to_block", "open", "down_to_block", "close",
    "up_from_block", "to_circle_2", "circle_2", "to_slot", "down_to_slot", "release",
    "up_from_slot"};
const int kSegmentReportStep[static_cast<int>(Segment::kCount)] = {4, 5, 7, 7, 8, 9, 10,
                                                                    11, 13, 15, 15, 16, 17, 18};

namespace {

// The planner's parts (planner_route, planner_clearance, planner_timing), unqualified here.
using namespace detail;

double yawOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  return std::atan2(r(1, 0), r(0, 0));
}

void checkFinite(const Eigen::MatrixXd& m, const char* what) {
  if (!m.allFinite()) throw std::invalid_argument(std::string(what) + " must be finite (no NaN or inf)");
}

// An optional request value (NaN: not given, `if_nan` says what then) within [0, hi] (`unit`).
void checkOptionalRange(double value, double hi, const char* field, const char* unit, const char* if_nan) {
  if (std::isnan(value) || (value >= 0.0 && value <= hi)) return;
  std::ostringstream msg;
  msg << field << " = " << value << " " << unit << " is out of range; allowed 0 .. " << hi << " " << unit
      << " (NaN: " << if_nan << ")";
  throw std::invalid_argument(msg.str());
}

class Planner {
 public:
  // level_pads: refuse every grasp whose pads lean more than max_pad_tilt_rad (the first pass).
  Planner(const Ur5Model& model, const PickPlaceRequest& req, const PlannerParams& params,
          bool level_pads)
      : model_(model), req_(req), params_(params), cls_(blockClass(req.block_class)),
        level_pads_(level_pads), started_(std::chrono::steady_clock::now()) {}

  // Whether the level_pads rule refused some grasp that the plan could otherwise have tried.
  bool padsRefused() const { return pads_refused_; }

  JointPath plan() {
    if (path_.q.empty()) {
      path_.push(req_.q_start, req_.fingers_start,
                 toolPose(model_, req_.q_start, params_.clik.tool_length_m), 0.0,
                 Segment::kUpToStd);
    }
    const Pose start = toolPose(model_, q(), params_.clik.tool_length_m);

    const double grasp_z = std::min(req_.block_position.z(),
                                    surfaceBaseZ(req_.block_position) -
                                        graspMinAboveSurfaceM(req_.block_position, params_));
    const Eigen::Vector3d grasp(req_.block_position.x(), req_.block_position.y(), grasp_z);
    // Where the block is set down (its centre resting there, world frame): the class's slot, or
    // the request's place. The release holds it release_above_slot_m (or the request's
    // release_above_m) higher (world +z; base z points down, so the offset is added in world
    // terms for either).
    const Eigen::Vector3d place_world =
        req_.has_place ? baseToWorld(req_.place_position) : cls_.slotPositionWorld();
    const Eigen::Vector3d release = worldToBase(
        place_world + Eigen::Vector3d(0, 0, std::isnan(req_.release_above_m) ? params_.release_above_slot_m
                                                                               : req_.release_above_m));
    const double z_travel = tcpTravelZ(params_);
    const Eigen::Vector3d brick_std(grasp.x(), grasp.y(), z_travel);
    const Eigen::Vector3d release_std(release.x(), release.y(), z_travel);
    const Eigen::Vector3d start_std(start.position.x(), start.position.y(), z_travel);
    const double yaw0 = yawOf(start.orientation);
    const double open = fingerPositionOpen(cls_.widthM());
    const double closed = fingerPositionClosed(cls_.widthM());
    Orient start_o = lean(start_std, params_.near_axis_wrist_radius_m, model_, params_);
    start_o.yaw = yaw0;

    // 4: up (or down) to the travel height, the tool turned to point down keeping its yaw.
    {
      std::vector<Pose> d{start};
      std::vector<int> labels{static_cast<int>(Segment::kUpToStd)};
      appendLineSlerp(d, labels, Segment::kUpToStd, start.position, start_std, start.orientation,
                      start_o.quat(), params_);
      try {
        trackAndAppend(d, labels, "up to the travel height");
      } catch (const PlanningError&) {
        // Far from tool-down the straight way up can meet a singularity or a limit: go home in
        // joint space first (the TCP kept above the table), then up from there.
        if (!goHome()) throw;
        return plan();
      }
    }
    // 5-18. Near the base axis the tool leans; if the elbow or wrist 1 would come too close to
    // the back wall anywhere on the way, the plan is made again with more lean.
    Waypoints w{start_std, start_o, brick_std, grasp, release_std, release, open, closed,
                path_.q.size(), path_};
    std::vector<double> radii{params_.near_axis_wrist_radius_m};
    const double r_block = grasp.head<2>().norm();
    for (double extra : {0.20, 0.23, 0.26}) {
      if (extra > radii.back() && extra > r_block) radii.push_back(extra);
    }
    // Each radius is tried with the tool leaning towards the axis (the wrist straight out) and,
    // where that fails, leaning about the fingers' closing line (the fingers stay level, so the
    // lower pad does not dip towards the table and a thin block stays between the pads).
    std::vector<LeanChoice> leans;
    for (double r : radii) leans.push_back({LeanMode::kRadial, r});
    if (r_block < radii.back()) {
      for (double r : radii) leans.push_back({LeanMode::kLevelFingers, r});
    }
    std::string reason;
    if (tryLeans(w, leans, reason)) return output();
    // Where all of those fail near the axis, mostly for a thin (Z1) block: the lean that keeps
    // the folded arm's elbow off the back wall at the travel height dips the lower pad so far
    // that the TCP must rise above the body's top less min_pad_overlap_m, and the smaller lean
    // that keeps the pads on the body brings the elbow too near the wall up there. The arm is
    // less folded at the grasp, 0.34 m lower, where the smaller lean may keep it clear: each
    // lean again, held above the block and turned to as much as keeps the pads on the body
    // on the lowest lean_turn_m of the way down (and back on the way up). Tried only after every
    // attempt above, so that what they plan is planned exactly as before, as fast.
    std::vector<LeanChoice> less = leans;
    for (LeanChoice& c : less) c.less_lean_at_grasp = true;
    if (r_block < radii.back()) {
      std::string ignored;  // the attempts above failed first: theirs is the reason reported
      if (tryLeans(w, less, ignored)) return output();
    }
    // Last, for a long block: grasped off its centre, along its length towards the side away
    // from the base axis, where the tool leans less (a thin block 0.16 m from the axis is
    // refused at some yaws, not at 0.18 m) and the gripper stands further from the strip. The
    // block hangs off-centre in the pads; the release sets its centre on the slot all the same
    // (pickAndPlace carries the centre's offset from the TCP). Only after every centred grasp,
    // so that what those plan is planned exactly as before.
    const double reach = cls_.lengthM() / 2 - kPadWidthM / 2 - kOffCentreMarginM;
    if (reach > kMinOffCentreM && r_block >= kOffCentreMinAxisM) {
      const Eigen::Vector2d u(std::cos(req_.block_yaw), std::sin(req_.block_yaw));
      const double outward = grasp.head<2>().dot(u) >= 0.0 ? 1.0 : -1.0;
      for (double share : {1.0, 0.5}) {
        const Eigen::Vector3d shift(outward * share * reach * u.x(), outward * share * reach * u.y(), 0.0);
        Waypoints off = w;
        off.grasp = grasp + shift;
        off.brick_std = brick_std + shift;
        std::string ignored;
        if (tryLeans(off, leans, ignored)) return output();
        if (off.grasp.head<2>().norm() < radii.back() && tryLeans(off, less, ignored)) return output();
      }
    }
    throw PlanningError(reason);
  }

 private:
  // An off-centre grasp keeps the pads this far (m) inside the block's ends, and is tried only
  // where it can move the grasp at least kMinOffCentreM along the block.
  static constexpr double kOffCentreMarginM = 0.004;
  static constexpr double kMinOffCentreM = 0.01;
  // ... and only for a block outside the disc under the base axis that SPEC.md gives as out of
  // reach (about 0.1 m): one lying under the base is refused as before, not grasped by its end.
  static constexpr double kOffCentreMinAxisM = 0.1;

  // What steps 5-18 go through, fixed for every attempt: the start at the travel height (and
  // its orientation), above the block, the grasp, above the release and the release (base
  // frame, m), the fingers open / closed (m), and the path before step 5 (its sample count).
  struct Waypoints {
    Eigen::Vector3d start_std;
    Orient start_o;
    Eigen::Vector3d brick_std, grasp, release_std, release;
    double open, closed;
    size_t mark;
    FinePath before;  // corner blends may change the last samples before mark
  };

  // Plans steps 5-18 with each lean of `leans` in turn, each with every strip lean, until one
  // reaches everything and keeps the gripper and the forearm clear: true then, with the plan in
  // path_. Else false, and `reason` says why the last attempt without a strip lean failed (the
  // one to report).
  bool tryLeans(const Waypoints& w, const std::vector<LeanChoice>& leans, std::string& reason) {
    const int n_attempts = static_cast<int>(leans.size()) * kStripLevels;
    reason.clear();
    // The polar route is tried first where it applies; if no attempt succeeds with it, all are
    // made again on the report's circle route, whose failure is the one reported.
    allow_polar_ = params_.polar_route;
    polar_used_ = false;
    for (int attempt = 0; attempt < n_attempts; ++attempt) {
      const LeanChoice& choice = leans[attempt / kStripLevels];
      const int strip_level = attempt % kStripLevels;
      path_ = w.before;
      std::string failure;
      bool made = true;  // false: the attempt would repeat one made before (nothing to learn)
      bool strip_may_help = true;
      try {
        made = pickAndPlace(w, choice, strip_level);
        if (made) {
          blendCorners(path_, 1, model_, params_);
          const size_t hit = gripperHit(path_, w.mark, model_, params_);
          const bool gripper_ok = hit == kNoHit;
          strip_may_help = !gripper_ok;
          if (gripper_ok) {
            const double forearm_y = forearmMaxBaseY(model_, path_, w.mark);
            if (forearmClearsWall(forearm_y, params_)) return true;
            failure = wallMessage(forearm_y, req_.block_position,
                                  wallWhere(forearmNearestWallSample(model_, path_, w.mark)));
          } else {
            failure = "unreachable: the gripper would hit the strip or the back wall next to " +
                      std::string(hitNearRelease(path_, hit) ? releaseName() : "the block");
          }
        }
      } catch (const PlanningError& e) {
        failure = e.what();
        strip_may_help = strip_level > 0;  // a strip lean cannot mend what fails without one
      }
      if (made) {
        if (strip_level == 0 || reason.empty()) reason = failure;
        if (!strip_may_help) {  // on to the next wrist radius
          attempt = (attempt / kStripLevels) * kStripLevels + kStripLevels - 1;
        }
      }
      if (attempt + 1 == n_attempts && allow_polar_ && polar_used_) {
        allow_polar_ = false;
        reason.clear();
        attempt = -1;
      }
    }
    if (reason.empty()) reason = "unreachable: no lean of the tool reaches the block";
    return false;
  }

  // Steps 5-18 with the tool leaning (near the base axis) as `choice` says, and the strip lean
  // strip_level (withStripLean). False (the path unchanged) where a less_lean_at_grasp choice
  // would lean at the grasp as much as above it: the same plan as without it.
  bool pickAndPlace(const Waypoints& w, const LeanChoice& choice, int strip_level) {
    const Eigen::Vector3d& brick_std = w.brick_std;
    const Eigen::Vector3d& grasp = w.grasp;
    const Eigen::Vector3d& release_std = w.release_std;
    const double open = w.open;
    // The orientation at grasp yaw `yaw` with the near-axis lean's tilt scaled by `scale`.
    auto leaned = [&](double yaw, double scale) {
      Orient o = choice.mode == LeanMode::kRadial
                     ? lean(brick_std, choice.wrist_r, model_, params_)
                     : leanLevel(brick_std, choice.wrist_r, yaw, model_, params_);
      o.yaw = yaw;
      o.tilt *= scale;
      return withStripLean(o, strip_level, params_);
    };
    auto grasp_orient = [&](double yaw) { return leaned(yaw, 1.0); };
    // The pads (centred on the TCP) must still close on the body: TCP below the block's top.
    const double top_base_z = req_.block_position.z() - cls_.heightM() / 2;  // base z points down
    auto pads_on_block = [&](const Orient& o) {
      return std::min(grasp.z(), graspZLimit(o, open, req_.block_position, params_)) >=
             top_base_z + params_.min_pad_overlap_m;
    };
    if (choice.less_lean_at_grasp) {
      // Where the pads stay on the block at the lean above it, whichever grasp yaw (the block's
      // modulo its grasp symmetry) the transfer chooses, leaning less would plan what the same
      // choice without it did.
      const double sym = cls_.graspSymmetryRad();
      bool all_fit = true;
      for (int k = 0; k * sym < 2.0 * M_PI - 1e-9 && all_fit; ++k) {
        all_fit = pads_on_block(grasp_orient(req_.block_yaw + k * sym));
      }
      if (all_fit) return false;
    }
    // 5-7: around the circle to above the block, turning to the grasp yaw.
    const Orient above_o = transfer(w.start_std, w.start_o, brick_std, req_.block_yaw,
                                    Segment::kToCircle, Segment::kCircle, Segment::kToBlock,
                                    "the block", grasp_orient, cls_.graspSymmetryRad(),
                                    [&](double yaw) {
                                      return housingOverStrip(req_.block_position, yaw, params_);
                                    });
    Orient grasp_o = above_o;
    if (choice.less_lean_at_grasp && !pads_on_block(above_o)) {
      // The folded arm above the block needs the lean for the wall; lower down its elbow stands
      // further from the wall, and the grasp leans only as much as keeps the pads on the body
      // (the largest such share of the lean, to 1 %), but keeps the wrist centre
      // near_axis_wrist_radius_m from the axis.
      double lo = 0.0, hi = 1.0;
      for (int i = 0; i < 7; ++i) {
        const double mid = 0.5 * (lo + hi);
        (pads_on_block(leaned(above_o.yaw, mid)) ? lo : hi) = mid;
      }
      grasp_o = leaned(above_o.yaw, lo);
      const Eigen::Vector3d wrist =
          grasp - wristToTcpM(model_, params_) * (grasp_o.quat() * Eigen::Vector3d::UnitZ());
      if (!pads_on_block(grasp_o) ||
          wrist.head<2>().norm() < params_.near_axis_wrist_radius_m - 1e-9) {
        throw PlanningError("unreachable: leaning this far, the pads would pass above the block");
      }
    }
    const Eigen::Vector3d g(grasp.x(), grasp.y(),
                            std::min(grasp.z(), graspZLimit(grasp_o, open, req_.block_position, params_)));
    if (!pads_on_block(grasp_o)) {
      throw PlanningError("unreachable: leaning this far, the pads would pass above the block");
    }
    const double pad_tilt = padTiltRad(grasp_o);
    if (level_pads_ && pad_tilt > params_.max_pad_tilt_rad + 1e-9) {
      pads_refused_ = true;
      // Squeezed between leaning pads, the block turns to them, one edge lifted off the table,
      // and stays so in the grasp: carried tilted and released higher than the plan holds it,
      // it drops and slides in its slot. The lean about the closing line keeps the pads upright.
      throw PlanningError("unreachable: leaning this way, the pads would stand " +
                          std::to_string(pad_tilt * 180.0 / M_PI) +
                          " deg off upright at the grasp (max_pad_tilt_rad)");
    }
    gripper(open, Segment::kOpen);                                                  // 8
    if (choice.less_lean_at_grasp) {
      lineTurning(brick_std, g, above_o, grasp_o, Segment::kDownToBlock, "down to the block");
    } else {
      line(brick_std, g, grasp_o, Segment::kDownToBlock, "down to the block");      // 9
    }
    gripper(w.closed, Segment::kClose);                                             // 10
    if (choice.less_lean_at_grasp) {
      lineTurning(g, brick_std, grasp_o, above_o, Segment::kUpFromBlock, "up from the block");
    } else {
      line(g, brick_std, grasp_o, Segment::kUpFromBlock, "up from the block");      // 11
    }
    // 12-15: around the circle to above the slot (or the place); the slot yaw is a world yaw
    // (base: minus), the place's a base yaw already. The block keeps the tilt it was grasped
    // with: lean the tool alike so that it stands upright (at a place too: a lean of the place's
    // own would tip the block).
    // With a required tool yaw at the place, the transfer's candidates are that yaw modulo pi
    // alone (a square's quarter turns, which would swing the opened fingers onto the blocks
    // standing beside the place, are left out).
    const bool tool_yaw_given = req_.has_place && std::isfinite(req_.place_tool_yaw);
    const double release_yaw_target =
        tool_yaw_given ? req_.place_tool_yaw : (req_.has_place ? req_.place_yaw : -kSlotYawRad);
    // Only the slot has neighbours for a square block's opened fingers to push.
    std::function<bool(double)> avoid_at_release = nullptr;
    if (!req_.has_place) {
      avoid_at_release = [&](double yaw) { return fingersReachNeighbourSlots(cls_, yaw, open); };
    }
    const std::string where = releaseName();
    const Orient release_o = transfer(brick_std, above_o, release_std, release_yaw_target,
                                      Segment::kToCircle2, Segment::kCircle2, Segment::kToSlot,
                                      where, [&](double yaw) {
                                        Orient o;
                                        o.yaw = yaw;
                                        o.tilt = grasp_o.tilt;
                                        o.axis = Eigen::AngleAxisd(yaw - grasp_o.yaw,
                                                                   Eigen::Vector3d::UnitZ()) *
                                                 grasp_o.axis;
                                        return o;
                                      },
                                      tool_yaw_given ? M_PI : cls_.yawSymmetryRad(), avoid_at_release);
    // The block centre, held where it was at the grasp relative to the tool, goes to the slot
    // (place) centre + release_above_slot_m (`release` is the TCP there for a TCP grasping the
    // centre).
    const Eigen::Vector3d centre_offset = req_.block_position - g;  // block centre - TCP, base
    const Eigen::Vector3d held = release_o.quat() * (grasp_o.quat().conjugate() * centre_offset);
    const Eigen::Vector3d rel = w.release - held;
    line(release_std, rel, release_o, Segment::kDownToSlot, "down to " + where);    // 16
    gripper(open, Segment::kRelease);                                               // 17
    line(rel, release_std, release_o, Segment::kUpFromSlot, "up from " + where);    // 18
    grasp_yaw_ = grasp_o.yaw;
    release_yaw_ = release_o.yaw;
    grasp_tilt_ = grasp_o.tilt;
    return true;
  }

  const Ur5Model& model_;
  const PickPlaceRequest& req_;
  const PlannerParams& params_;
  const BlockClassInfo& cls_;
  const bool level_pads_;
  bool pads_refused_ = false;
  const std::chrono::steady_clock::time_point started_;
  FinePath path_;
  // What the last pickAndPlace chose (the output's grasp_yaw, release_yaw, grasp_tilt).
  double grasp_yaw_ = 0.0, release_yaw_ = 0.0, grasp_tilt_ = 0.0;
  bool homed_ = false;
  bool allow_polar_ = false;  // transfers may take the polar route (PlannerParams::polar_route)
  bool polar_used_ = false;   // some transfer took it

  const Vector6d& q() const { return path_.q.back(); }
  const Eigen::Vector2d& fingers() const { return path_.fingers.back(); }

  // Where the block is released, for messages.
  std::string releaseName() const { return req_.has_place ? "the place" : "the slot"; }
  // Where along the path sample k lies, for a refusal's message: at the block, on the way, or
  // at the release (a place near the base axis folds the forearm towards the wall there).
  std::string wallWhere(size_t k) const {
    const int s = path_.segment[k];
    if (s <= static_cast<int>(Segment::kUpFromBlock)) return "at the block";
    if (s < static_cast<int>(Segment::kDownToSlot)) return "on the way to " + releaseName();
    return "setting it down at " + releaseName();
  }

  // Appends a joint-space move from the current q to params.home_q (labelled up_to_std);
  // false (appending nothing) if the TCP would pass lower than 5 cm above the table.
  bool goHome() {
    if (homed_) return false;
    homed_ = true;
    path_.truncate(1);
    const Vector6d q0 = q(), q1 = params_.home_q;
    const int n = std::max(1, static_cast<int>(std::ceil(
                                  (q1 - q0).cwiseAbs().maxCoeff() / params_.clik.max_joint_step)));
    const double table_z = worldZToBaseZ(kTableTopZM);
    std::vector<Pose> poses;
    for (int i = 1; i <= n; ++i) {
      const Vector6d qi = q0 + (q1 - q0) * (static_cast<double>(i) / n);
      poses.push_back(toolPose(model_, qi, params_.clik.tool_length_m));
      if (poses.back().position.z() > table_z - 0.05) return false;
    }
    for (int i = 1; i <= n; ++i) {
      path_.push(q0 + (q1 - q0) * (static_cast<double>(i) / n), fingers(), poses[i - 1], 0.0,
                 Segment::kUpToStd);
    }
    return true;
  }

  // PlanningError once the plan has taken longer than params.max_planning_s of wall time: no
  // request may hold the planner (and its caller's thread) for long.
  void checkBudget(const std::string& what) const {
    const double spent =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
    if (spent > params_.max_planning_s) {
      std::ostringstream msg;
      msg << "planning budget exceeded: " << spent << " s spent before the path " << what
          << " (at most " << params_.max_planning_s << " s)";
      throw PlanningError(msg.str());
    }
  }

  // Tracks desired[0..] (desired[0] = where the path stands now) and checks it; returns false
  // (appending nothing) if it leaves the joint limits and allow_limit_failure.
  bool trackAndAppend(const std::vector<Pose>& desired, const std::vector<int>& labels,
                      const std::string& what, bool allow_limit_failure = false) {
    if (desired.size() < 2) return true;
    checkBudget(what);
    const TrackResult tr = trackPath(model_, q(), desired, params_.clik);
    if (tr.max_pos_error_m > params_.track_tolerance_m ||
        tr.max_rot_error_rad > params_.track_tolerance_rad) {
      std::ostringstream msg;
      msg << "unreachable: the tool cannot follow the path " << what << " (tracking error "
          << tr.max_pos_error_m * 1000 << " mm, " << tr.max_rot_error_rad * 180 / M_PI
          << " deg; target at base (" << desired.back().position.transpose() << ") m)";
      throw PlanningError(msg.str());
    }
    for (size_t k = 1; k < tr.q.size(); ++k) {
      if (!model_.withinLimits(tr.q[k])) {
        if (allow_limit_failure) return false;
        std::ostringstream msg;
        msg << "unreachable within the joint limits: the path " << what
            << " needs q = (" << tr.q[k].transpose() << ") rad";
        throw PlanningError(msg.str());
      }
    }
    for (size_t k = 1; k < tr.q.size(); ++k) {
      path_.push(tr.q[k], fingers(), desired[k], 0.0, static_cast<Segment>(labels[k]));
    }
    return true;
  }

  void line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& o, Segment seg,
            const std::string& what) {
    std::vector<Pose> d{path_.desired.back()};
    std::vector<int> labels{static_cast<int>(seg)};
    appendLine(d, labels, seg, a, b, o, o, params_);
    trackAndAppend(d, labels, what);
  }

  // The way down to or up from a grasp that leans less than the tool above it
  // (appendLineTurning), tracked.
  void lineTurning(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& oa,
                   const Orient& ob, Segment seg, const std::string& what) {
    std::vector<Pose> d{path_.desired.back()};
    std::vector<int> labels{static_cast<int>(seg)};
    appendLineTurning(d, labels, seg, a, b, oa, ob, params_);
    trackAndAppend(d, labels, what);
  }

  void gripper(double target, Segment seg) {
    const double from = fingers()(0);
    const double travel = std::abs(target - from);
    const int n = std::max(1, static_cast<int>(std::ceil(travel / 0.002)));
    const double h = travel / params_.finger_speed / n;
    for (int i = 1; i <= n; ++i) {
      const double f = from + (target - from) * i / n;
      path_.push(q(), Eigen::Vector2d(f, f), path_.desired.back(), std::max(h, 1e-3), seg);
    }
    const double settle = seg == Segment::kClose     ? params_.grip_settle_s
                          : seg == Segment::kRelease ? params_.release_settle_s
                                                     : 0.0;
    const int n_settle = static_cast<int>(std::ceil(settle / 0.05));
    for (int i = 0; i < n_settle; ++i) {
      path_.push(q(), fingers(), path_.desired.back(), settle / n_settle, seg);
    }
  }

  // Steps 5-7 / 13-15: from `from` (orientation o_from) to `to`, ending with a yaw equal to
  // yaw_target modulo sym (rad: the grasp's or the footprint's symmetry). Returns the
  // orientation reached.
  Orient transfer(const Eigen::Vector3d& from, const Orient& o_from, const Eigen::Vector3d& to,
                  double yaw_target, Segment s_in, Segment s_arc, Segment s_out,
                  const std::string& goal, const std::function<Orient(double)>& final_orient,
                  double sym, const std::function<bool(double)>& avoid = nullptr) {
    const int n = params_.circle_points;
    const int ka = nearestCirclePoint(from, params_), kb = nearestCirclePoint(to, params_);
    // the shorter direction, unless it would turn the shoulder pan past its limits
    const std::vector<int> directions = circleDirections(from, to, ka, kb, q()(0), model_, params_);
    for (size_t dir = 0; dir < directions.size(); ++dir) {
      const int steps = directions[dir];
      const double dq1 =
          predictedPanChange(from, to, circleRouteAzimuthChange(from, to, ka, steps, n), q()(0));
      const bool last_dir = dir + 1 == directions.size();
      // Candidate final yaws, the target modulo sym, best first (rankedFinalYaws: wrist 3 kept
      // inside its limits, then the smallest wrist turn); the best three are tried.
      const std::vector<double> yaws =
          rankedFinalYaws(o_from.yaw, yaw_target, sym, dq1, q()(5), model_, params_, final_orient,
                          avoid);
      const int tries = 3;
      for (int t = 0; t < tries; ++t) {
        const Orient o_to = final_orient(yaws[t]);
        std::vector<Pose> d{path_.desired.back()};
        std::vector<int> labels{static_cast<int>(s_in)};
        if (appendTransfer(d, labels, s_in, s_arc, s_out, from, o_from, to, o_to, ka, kb, steps,
                           allow_polar_, params_)) {
          polar_used_ = true;
        }
        if (trackAndAppend(d, labels, "to above " + goal, !(last_dir && t + 1 == tries))) {
          return o_to;
        }
      }
    }
    throw PlanningError("unreachable within the joint limits: no wrist turn reaches above " + goal);
  }

  // Samples the fine path for output (planner_timing.hpp), with what the plan chose.
  JointPath output() {
    timeArmRuns(path_, params_);
    JointPath out = sampleForOutput(path_, params_);
    out.grasp_yaw = grasp_yaw_;
    out.release_yaw = release_yaw_;
    out.grasp_tilt = grasp_tilt_;
    return out;
  }
};

}  // namespace

JointPath planPickAndPlace(const Ur5Model& model, const PickPlaceRequest& request,
                           const PlannerParams& params) {
  checkFinite(request.q_start, "the start joint positions");
  checkFinite(request.fingers_start, "the start finger positions");
  checkFinite(request.block_position, "the block position");
  if (!std::isfinite(request.block_yaw)) throw std::invalid_argument("the block yaw must be finite");
  if (request.has_place) {
    checkFinite(request.place_position, "place_position (the block centre at the place)");
    if (!std::isfinite(request.place_yaw)) {
      throw std::invalid_argument("place_yaw (the block's yaw at the place) must be finite");
    }
    if (!std::isnan(request.place_tool_yaw)) {
      if (!std::isfinite(request.place_tool_yaw)) {
        throw std::invalid_argument("place_tool_yaw must be finite (NaN: any the class allows)");
      }
      const double sym = blockClass(request.block_class).yawSymmetryRad();
      if (std::abs(std::remainder(request.place_tool_yaw - request.place_yaw, sym)) > 1e-6) {
        std::ostringstream msg;
        msg << "place_tool_yaw " << request.place_tool_yaw << " rad is not allowed: allowed the place's yaw "
            << request.place_yaw << " rad plus a multiple of " << sym << " rad (the footprint's symmetry)";
        throw std::invalid_argument(msg.str());
      }
    }
  } else if (!std::isnan(request.place_tool_yaw)) {
    throw std::invalid_argument("place_tool_yaw goes with a place: the slot's release yaw is the planner's");
  }
  checkOptionalRange(request.release_above_m, kMaxReleaseAboveM, "release_above_m", "m",
                     "the planner's release_above_slot_m");
  checkOptionalRange(request.max_pad_tilt_rad, kMaxPadTiltLimitRad, "max_pad_tilt_rad", "rad",
                     "the planner's max_pad_tilt_rad, or leaning pads where it must");
  Vector6d lo = model.q_min.array() - 1e-3, hi = model.q_max.array() + 1e-3;
  if ((request.q_start.array() < lo.array()).any() || (request.q_start.array() > hi.array()).any()) {
    std::ostringstream msg;
    msg << "the start configuration (" << request.q_start.transpose()
        << ") rad is outside the joint limits";
    throw std::invalid_argument(msg.str());
  }
  if (params.max_joint_speed > model.max_joint_speed) {
    throw std::invalid_argument("max_joint_speed of the planner exceeds the robot's");
  }
  blockClass(request.block_class);  // throws for an unknown class
  // Measured joints may stand a hair outside their ranges: the path starts from the clamped
  // values, so that every point of it is a valid command.
  PickPlaceRequest clamped = request;
  clamped.q_start = request.q_start.cwiseMax(model.q_min).cwiseMin(model.q_max);
  clamped.fingers_start = request.fingers_start.cwiseMax(0.0).cwiseMin(kFingerMaxM);
  // A request's own pad limit holds without exception: its block must arrive upright.
  if (!std::isnan(request.max_pad_tilt_rad)) {
    PlannerParams strict = params;
    strict.max_pad_tilt_rad = request.max_pad_tilt_rad;
    return Planner(model, clamped, strict, true).plan();
  }
  // First with the pads kept upright at the grasp; where no such plan exists, as before that
  // rule: a block carried tilted is better than one left on the table.
  Planner level(model, clamped, params, true);
  try {
    return level.plan();
  } catch (const PlanningError&) {
    if (!level.padsRefused()) throw;
  }
  return Planner(model, clamped, params, false).plan();
}

}  // namespace ur5
