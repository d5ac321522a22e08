// phi2: visit RED, then GREEN, then ORANGE, never touching BLUE.
// A unicycle (x, y, heading, speed, turn rate) starting at rest at (-1, -1).
state x, y, theta, v, omega

param r = 0.4                    // radius of BLUE

pred red    = x in [0.0, 0.9] & y in [-1.0, -0.5]
pred green  = x in [0.2, 0.7] & y in [0.8, 1.2]
pred orange = x in [-1.0, -0.7] & y in [-0.2, 0.5]
pred blue   = dist((x, y), (0, 0)) <= r

// Nested eventually makes the order: GREEN must come at or after the RED visit,
// ORANGE at or after GREEN. The automaton remembers how far along the robot is.
spec phi2 = F (red & F (green & F orange))
          & G !blue
