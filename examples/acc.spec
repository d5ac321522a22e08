// Adaptive cruise control: keep a safe distance, and whenever the lead car is far
// away, be back at the reference speed within delta steps.
// State of the paper's car-following model; dt = 0.01 s, so 50 steps are 0.5 s.
state p_ego, v_ego, d_lead, v_rel

param v_ref  = 15                // m/s, the cruise speed
param t_safe = 1.4               // s, the time gap
param d_safe = 5                 // m, never closer than this
param delta  = 50                // steps to get back to v_ref
param eps    = 1                 // m/s, how close to v_ref counts as there

// A def is a named real-valued expression; it is inlined where it is used.
def d_follow = d_safe + t_safe * v_ego   // time-gap following distance

pred safe   = d_lead > d_safe    // strict and non-strict comparisons mean the same
pred far    = d_lead > d_follow
pred at_ref = abs(v_ego - v_ref) < eps

// A bound may be a param: F[0,delta] is F[0,50].
spec acc = G safe & G (far -> F[0,delta] (at_ref | !far))
