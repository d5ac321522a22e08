// car: phi1 for a car (examples/car.toml): reach RED, GREEN and GOAL in any order, never touching BLUE.
// The scene of docs/baselines.md, the paper's Table I, for a kinematic bicycle
// starting at (-1, -1) at rest, facing along x.
state x, y, theta, v             // position (m), heading (rad), speed (m/s)

param r = 0.4                    // radius of BLUE; try `--param r=0.3`

// Boxes are conjunctions of four half-planes: `x in [a, b]` is `x >= a & x <= b`,
// so each box contributes four atomic predicates to the automaton.
pred red   = x in [0.0, 0.9] & y in [-1.0, -0.5]
pred green = x in [0.2, 0.7] & y in [0.8, 1.2]
// The paper's |x - x_goal| <= delta in the infinity norm, delta = 0.2.
pred goal  = x in [0.8, 1.2] & y in [0.8, 1.2]
// A disk is one predicate: mu = r - dist, smooth except at the centre.
pred blue  = dist((x, y), (0, 0)) <= r

// `G![0,5]` is the strong form: six consecutive samples inside the trace, so a
// visit at the very end of the plan does not count (plain `G[0,5]` would).
spec phi1 = F G![0,5] red
          & F G![0,5] green
          & F goal
          & G !blue
