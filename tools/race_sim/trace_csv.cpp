#include "trace_csv.hpp"

#include <numbers>

namespace racetick::race_sim {

TraceCsv::TraceCsv(const std::string& path) {
  if (path.empty()) return;
  out_.open(path);
  out_ << "t,state,n,e,d,vn,ve,vd,roll_deg,pitch_deg,yaw_deg,fused_valid,gx,gy,gz,thr,cr,cp,cy,sim_gates,"
          "collisions,n_det,target,corners,pnp\n";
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
       << r.corners.has_value() << "," << r.pnp_pose.has_value() << "\n";
}

}  // namespace racetick::race_sim
