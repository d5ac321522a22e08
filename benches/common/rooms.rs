//! The room family the compile and operator benches share: two targets to visit in
//! order and `n` box obstacles, at fixed seeded places (docs/performance.md).

/// Two targets and `n` boxes, at fixed seeded places in [-2, 2]^2.
pub fn room(n: usize) -> String {
    let mut state = 0x853c_49e6_748f_ea9bu64;
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut boxed = || {
        let (cx, cy, h) = (-1.8 + 3.6 * next(), -1.8 + 3.6 * next(), 0.05 + 0.15 * next());
        format!("x in [{:.3}, {:.3}] & y in [{:.3}, {:.3}]", cx - h, cx + h, cy - h, cy + h)
    };
    let mut src = format!("state x, y\npred r1 = {}\npred r2 = {}\n", boxed(), boxed());
    for i in 0..n {
        src.push_str(&format!("pred o{i} = {}\n", boxed()));
    }
    let obstacles: Vec<String> = (0..n).map(|i| format!("o{i}")).collect();
    src + &format!("spec s = F (r1 & F r2) & G !({})\n", obstacles.join(" | "))
}
