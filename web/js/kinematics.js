// Forward kinematics of the 3-joint arm (waist yaw, shoulder pitch, elbow pitch), base frame, metres.

export const default_links = { shoulder_height_m: 0.25, upper_arm_m: 0.25, forearm_m: 0.25 };

/** Link lengths from GET /api/v1/robot when it carries them, the configured defaults otherwise. */
export function links_of(robot) {
  const l = robot && robot.links ? robot.links : {};
  return {
    shoulder_height_m: Number(l.shoulder_height_m ?? default_links.shoulder_height_m),
    upper_arm_m: Number(l.upper_arm_m ?? default_links.upper_arm_m),
    forearm_m: Number(l.forearm_m ?? default_links.forearm_m),
  };
}

/** Joint positions of the arm: [base, shoulder, elbow, tool], each [x, y, z]. */
export function joint_points(q, links) {
  const h = links.shoulder_height_m, l2 = links.upper_arm_m, l3 = links.forearm_m;
  const c1 = Math.cos(q[0]), s1 = Math.sin(q[0]);
  const r2 = l2 * Math.cos(q[1]), z2 = h + l2 * Math.sin(q[1]);
  const r3 = r2 + l3 * Math.cos(q[1] + q[2]), z3 = z2 + l3 * Math.sin(q[1] + q[2]);
  return [[0, 0, 0], [0, 0, h], [r2 * c1, r2 * s1, z2], [r3 * c1, r3 * s1, z3]];
}

export function forward(q, links) { return joint_points(q, links)[3]; }
