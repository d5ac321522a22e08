// boat: a boat with drag in a current (examples/boat.toml, the `linear` model):
// reach the DOCK, passing the checkpoint MARK on the way, never hitting the ROCK.
state x, y, vx, vy               // position (m), velocity (m/s)

pred mark = x in [0.8, 1.2] & y in [-0.2, 0.2]
pred dock = x in [1.6, 2.0] & y in [0.8, 1.2]
pred rock = dist((x, y), (1.0, 0.7)) <= 0.2

spec moor = F (mark & F G![0,3] dock) & G !rock
