// drone: a quadrotor-like point mass in 3-D (a double integrator: it steers by its
// acceleration, so it cannot stop or turn at once). Pick up at PICK, drop at DROP,
// then land on PAD, never flying into the PILLAR, always under the ceiling and above
// the floor (without `G floor`, once PAD is reached the spec asks nothing more, and a
// plan's last samples are free to fall through the ground: z = -6.6 at the end).
state x, y, z, vx, vy, vz        // position (m), velocity (m/s)

pred pick   = x in [0.8, 1.2] & y in [-0.2, 0.2] & z in [0.3, 0.7]
pred drop   = x in [0.8, 1.2] & y in [1.8, 2.2] & z in [0.8, 1.2]
pred pad    = x in [-0.2, 0.2] & y in [1.8, 2.2] & z in [0.0, 0.2]
// The pillar stands across the straight way from PICK to DROP.
pred pillar = x in [0.6, 1.4] & y in [0.8, 1.2] & z in [0.0, 1.5]
pred under  = z <= 1.8
pred floor  = z >= 0

spec deliver = F (pick & F (drop & F pad)) & G !pillar & G under & G floor
