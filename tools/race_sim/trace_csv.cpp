#include "trace_csv.hpp"

#include <numbers>

#include "racetick/harness/estimate_errors.hpp"

namespace racetick::race_sim {

TraceCsv::TraceCsv(const std::string& path, bool with_estimate) : with_estimate_(with_estimate) {
  if (path.empty()) return;
  out_.open(path);
  out_ << "t,state,n,e,d,vn,ve,vd,roll_deg,pitch_deg,yaw_deg,fused_valid,gx,gy,gz,thr,cr,cp,cy,sim_gates,"
          "collisions,n_det,target,corners,pnp";
  if (with_estimate_)
    out_ << ",est_n,est_e,est_d,est_vn,est_ve,est_vd,err_att_deg,err_pos_m,err_vel_mps,fix_gate,"
            "fixes_accepted,fixes_rejected";
  out_ << "\n";
}

void TraceCsv::write(const sim::SimStep& s, const TickRecord& r) {
  if (!out_.is_open()) return;
  const Eigen::Vector3d e = s.state.q_wb.toRotationMatrix().eulerAngles(2, 1, 0) * 180.0 / std::numbers::pi;
  const auto& p = s.state.p_world_ned_m;
  const auto& v = s.state.v_world_ned_mps;
  out_ << s.t_s << "," << to_string(r.state) << "," << p.x() << "," << p.y() << "," << p.z() << "," << v.x()
       << "," << v.y() << "," << v.z() << "," << e.z() << "," << e.y() << "," << e.x() << "," << r.fused.valid
       << "," << r.fused.p_body_gate_m.x() << "," << r.fused.p_body_gate_m.y() << ","
       << r.fused.p_body_gate_m.z() << "," << r.command.throttle << "," << r.command.roll << ","
       << r.command.pitch << "," << r.command.yaw << "," << s.gates_passed << "," << s.collisions << ","
       << r.detections.size() << "," << (r.target_index ? static_cast<int>(*r.target_index) : -1) << ","
       << r.corners.has_value() << "," << r.pnp_pose.has_value();
  if (with_estimate_) {
    const auto& ep = r.drone.p_world_ned_m;
    const auto& ev = r.drone.v_world_ned_mps;
    const harness::EstimateError err = harness::estimate_error(r.drone, s.state);
    out_ << "," << ep.x() << "," << ep.y() << "," << ep.z() << "," << ev.x() << "," << ev.y() << "," << ev.z()
         << "," << err.attitude_rad * 180.0 / std::numbers::pi << "," << err.position_m << ","
         << err.velocity_mps << "," << r.drone.last_fix_gate << "," << r.drone.fixes_accepted << ","
         << r.drone.fixes_rejected;
  }
  out_ << "\n";
}

PilotTraceCsv::PilotTraceCsv(const std::string& trace_path) {
  if (trace_path.empty()) return;
  out_.open(trace_path + ".pilot.csv");
  out_ << "t,fallback,reanchored,target_gate,plan_time_s,pass_speed_mps,ref_n,ref_e,ref_d,ref_vn,ref_ve,ref_"
          "vd,"
          "aref_n,aref_e,aref_d,acmd_n,acmd_e,acmd_d\n";
}

void PilotTraceCsv::write(double t_s, const TrajectoryPilotDebug& d) {
  if (!out_.is_open()) return;
  out_ << t_s << "," << d.fallback << "," << d.reanchored << "," << d.target_gate << "," << d.plan_time_s
       << "," << d.pass_speed_mps;
  for (const Eigen::Vector3d* v :
       {&d.p_ref_world_ned_m, &d.v_ref_world_ned_mps, &d.a_ref_world_ned_mps2, &d.a_cmd_world_ned_mps2})
    out_ << "," << v->x() << "," << v->y() << "," << v->z();
  out_ << "\n";
}

}  // namespace racetick::race_sim
