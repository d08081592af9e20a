//! Coefficients of DOP853, the explicit Runge–Kutta method of order 8(5,3) of
//! Dormand & Prince with a continuous extension (dense output) of order 7, as
//! implemented by E. Hairer and G. Wanner in the Fortran code `dop853.f`
//! (version of April 25, 1996; latest correction August 8, 2005), described in
//! E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
//! Equations I. Nonstiff Problems*, 2nd ed., Springer (1993), Section II.6.
//!
//! # Source
//!
//! Every number below was transcribed from the `parameter` statements of
//! subroutine `DP86CO` in
//!
//! * repository `scipy/scipy`, path `scipy/integrate/dop/dop853.f`,
//!   commit `21bb4d748bfdcec7dc90fb701f06b6ccad563db7`
//!   (Hairer's file, edited by J. C. Travers on 22 Feb 2009 only to rename
//!   `HINIT` to `HINIT853`).
//!
//! The transcription was checked, constant by constant (all 154 of them), to be
//! textually identical to the `parameter` statements of the copies of
//! `dop853.f` in `cpmech/hwode` (commit
//! `784b80fe5ed02670bd9f17a73489de42652c38b3`) and `weinbe58/dop-src-c`
//! (commit `180a089c520205a2eaaa58e46c0789e74a3fb82a`). The digits are those
//! printed in `dop853.f`, with the Fortran exponent marker `D` replaced by `e`
//! (`0.1234D+00` becomes `0.1234e+00`); nothing was rounded, so most literals
//! carry more digits than an `f64` can hold and are rounded by the compiler.
//!
//! # Stage numbering
//!
//! All indices are 0-based: index `i` is stage `i + 1` of the paper/code, and
//! the Fortran name `aIJ` is stored in `a[I - 1][J - 1]`. `dop853.f` reuses its
//! work arrays, which has been undone here, so that every coefficient sits at
//! its true stage:
//!
//! * stages 1..12 form the step; in the Fortran, stage 11 is stored in `K2`
//!   and stage 12 in `K3`;
//! * stage 13 is `f(x + h, y1)` at the new point `y1 = y0 + h Σ b_j k_j`
//!   (stored in `K4`; it is also stage 1 of the next step, FSAL);
//! * stages 14, 15, 16 are only computed for dense output (stored in `K10`,
//!   `K2`, `K3`).
//!
//! # One step, error estimate and dense output
//!
//! With `k_i = f(x + c_i h, y0 + h Σ_{j<i} a[i][j] k_j)`:
//!
//! * `y1 = y0 + h Σ_{j<12} b[j] k_j` (order 8);
//! * `err5 = h Σ_{j<12} er[j] k_j` is the 5th-order error estimate (`ERR`); the
//!   weights `b − er` define an embedded method of order 5;
//! * `err3 = h Σ_{j<12} (b[j] − bh[j]) k_j` is the 3rd-order error estimate
//!   (`ERR2`); the weights `bh` define an embedded method of order 3;
//! * dense output: with `ydiff = y1 − y0`, `bspl = h k1 − ydiff`,
//!   `cont = [y0, ydiff, bspl, ydiff − h k13 − bspl, h Σ_j d[0][j] k_j, …,
//!   h Σ_j d[3][j] k_j]` (the sums running over all 16 stages), the solution at
//!   `x + θh` is (function `CONTD8`)
//!   `cont0 + θ(cont1 + (1−θ)(cont2 + θ(cont3 + (1−θ)(cont4 + θ(cont5 +
//!   (1−θ)(cont6 + θ cont7))))))`, a polynomial of degree 7 in `θ` whose
//!   error is `O(h^8)` (a continuous extension of order 7).
//!
//! `dop853.f` combines the two estimates as `err = |h| E5² / sqrt(n (E5² +
//! 0.01 E3²))`, where `E5²` and `E3²` are the squared scaled norms of
//! `Σ er_j k_j` and `Σ (b_j − bh_j) k_j` (`ERR` and `ERR2` before the final
//! line) and `n` is the dimension.

/// Number of stages of the 8th-order step (k1..k12); stage 13 (`f(x + h, y1)`)
/// is the first stage of the next step.
pub(crate) const DOP853_STEP_STAGES: usize = 12;

/// Total number of stages including the dense-output stages: the 12 stages of
/// the step, stage 13 = `f(x + h, y1)`, and the extra stages 14..16.
pub(crate) const DOP853_DENSE_STAGES: usize = 16;

/// Butcher tableau of DOP853 together with its error and dense-output
/// coefficients (see the module documentation for the formulas).
pub(crate) struct Dop853Tableau {
    /// Nodes c_i of the 16 stages (0-based: index 0 = stage 1, `c[0] = 0`;
    /// index 11 = stage 12 and index 12 = stage 13 = `f(t + h, y1)` both have
    /// `c = 1`; indices 13..15 are the dense-output stages 14..16).
    pub c: [f64; 16],
    /// `a[i][j]`, 16×16, strictly lower-triangular; row 12 (stage 13) equals
    /// the 8th-order weights `b` (stage 13 is `f` at the new point). Rows 13..15
    /// are the extra stages of the dense output.
    pub a: [[f64; 16]; 16],
    /// The 8th-order weights `b_j`, on stages 1..12 (`B1`, `B6`..`B12`; the
    /// others are zero).
    pub b: [f64; 12],
    /// The error coefficients `er_j` (`ER1`, `ER6`..`ER12`) on stages 1..12:
    /// `b − er` are the weights of an embedded method of order 5, so
    /// `h Σ er_j k_j` estimates the error of that 5th-order solution.
    pub er: [f64; 12],
    /// The 3rd-order embedded weights `bhh` on the 12 stages (nonzero only at
    /// stages 1, 9, 12, from `BHH1`..`BHH3`); `h Σ (b_j − bh_j) k_j` is the
    /// second error estimate (`ERR2`) of `dop853.f`.
    pub bh: [f64; 12],
    /// Dense-output coefficients: `d[r][j]` for `r = 0..4` meaning `d4`, `d5`,
    /// `d6`, `d7` of `dop853.f`, `j` over the 16 stages (0-based: stage 13 =
    /// index 12 is `f` at the new point, 14..16 the extra stages).
    pub d: [[f64; 16]; 4],
}

/// The DOP853 coefficients of Hairer & Wanner's `dop853.f`.
#[allow(clippy::excessive_precision)]
pub(crate) const DOP853: Dop853Tableau = {
    let mut c = [0.0; DOP853_DENSE_STAGES];
    let mut a = [[0.0; DOP853_DENSE_STAGES]; DOP853_DENSE_STAGES];
    let mut b = [0.0; DOP853_STEP_STAGES];
    let mut er = [0.0; DOP853_STEP_STAGES];
    let mut bh = [0.0; DOP853_STEP_STAGES];
    let mut d = [[0.0; DOP853_DENSE_STAGES]; 4];

    // Nodes c2..c11 and c14..c16 (stage numbers as in dop853.f).
    c[1] = 0.526001519587677318785587544488e-01; // c2
    c[2] = 0.789002279381515978178381316732e-01; // c3
    c[3] = 0.118350341907227396726757197510e+00; // c4
    c[4] = 0.281649658092772603273242802490e+00; // c5
    c[5] = 0.333333333333333333333333333333e+00; // c6
    c[6] = 0.25e+00; // c7
    c[7] = 0.307692307692307692307692307692e+00; // c8
    c[8] = 0.651282051282051282051282051282e+00; // c9
    c[9] = 0.6e+00; // c10
    c[10] = 0.857142857142857142857142857142e+00; // c11
    c[13] = 0.1e+00; // c14
    c[14] = 0.2e+00; // c15
    c[15] = 0.777777777777777777777777777778e+00; // c16
    // Stage 12 (`CALL FCN(N,XPH,Y1,K3,...)`) and stage 13 (`CALL FCN(N,XPH,K5,K4,...)`)
    // are both evaluated at XPH = X + H.
    c[11] = 1.0;
    c[12] = 1.0;

    // 8th-order weights b1, b6..b12.
    b[0] = 5.42937341165687622380535766363e-2; // b1
    b[5] = 4.45031289275240888144113950566e0; // b6
    b[6] = 1.89151789931450038304281599044e0; // b7
    b[7] = -5.8012039600105847814672114227e0; // b8
    b[8] = 3.1116436695781989440891606237e-1; // b9
    b[9] = -1.52160949662516078556178806805e-1; // b10
    b[10] = 2.01365400804030348374776537501e-1; // b11
    b[11] = 4.47106157277725905176885569043e-2; // b12

    // Error coefficients er1, er6..er12 (`ER 1`, ..., `ER12` in dop853.f).
    er[0] = 0.1312004499419488073250102996e-01; // er1
    er[5] = -0.1225156446376204440720569753e+01; // er6
    er[6] = -0.4957589496572501915214079952e+00; // er7
    er[7] = 0.1664377182454986536961530415e+01; // er8
    er[8] = -0.3503288487499736816886487290e+00; // er9
    er[9] = 0.3341791187130174790297318841e+00; // er10
    er[10] = 0.8192320648511571246570742613e-01; // er11
    er[11] = -0.2235530786388629525884427845e-01; // er12

    // 3rd-order weights bhh1..bhh3, multiplying K1 (stage 1), K9 (stage 9) and
    // K3 (= stage 12) in `ERRI=K4-BHH1*K1-BHH2*K9-BHH3*K3`.
    bh[0] = 0.244094488188976377952755905512e+00; // bhh1
    bh[8] = 0.733846688281611857341361741547e+00; // bhh2
    bh[11] = 0.220588235294117647058823529412e-01; // bhh3

    // Stage matrix of the step, a21..a1211 (aij multiplies stage j in stage i).
    a[1][0] = 5.26001519587677318785587544488e-2; // a21
    a[2][0] = 1.97250569845378994544595329183e-2; // a31
    a[2][1] = 5.91751709536136983633785987549e-2; // a32
    a[3][0] = 2.95875854768068491816892993775e-2; // a41
    a[3][2] = 8.87627564304205475450678981324e-2; // a43
    a[4][0] = 2.41365134159266685502369798665e-1; // a51
    a[4][2] = -8.84549479328286085344864962717e-1; // a53
    a[4][3] = 9.24834003261792003115737966543e-1; // a54
    a[5][0] = 3.7037037037037037037037037037e-2; // a61
    a[5][3] = 1.70828608729473871279604482173e-1; // a64
    a[5][4] = 1.25467687566822425016691814123e-1; // a65
    a[6][0] = 3.7109375e-2; // a71
    a[6][3] = 1.70252211019544039314978060272e-1; // a74
    a[6][4] = 6.02165389804559606850219397283e-2; // a75
    a[6][5] = -1.7578125e-2; // a76
    a[7][0] = 3.70920001185047927108779319836e-2; // a81
    a[7][3] = 1.70383925712239993810214054705e-1; // a84
    a[7][4] = 1.07262030446373284651809199168e-1; // a85
    a[7][5] = -1.53194377486244017527936158236e-2; // a86
    a[7][6] = 8.27378916381402288758473766002e-3; // a87
    a[8][0] = 6.24110958716075717114429577812e-1; // a91
    a[8][3] = -3.36089262944694129406857109825e0; // a94
    a[8][4] = -8.68219346841726006818189891453e-1; // a95
    a[8][5] = 2.75920996994467083049415600797e1; // a96
    a[8][6] = 2.01540675504778934086186788979e1; // a97
    a[8][7] = -4.34898841810699588477366255144e1; // a98
    a[9][0] = 4.77662536438264365890433908527e-1; // a101
    a[9][3] = -2.48811461997166764192642586468e0; // a104
    a[9][4] = -5.90290826836842996371446475743e-1; // a105
    a[9][5] = 2.12300514481811942347288949897e1; // a106
    a[9][6] = 1.52792336328824235832596922938e1; // a107
    a[9][7] = -3.32882109689848629194453265587e1; // a108
    a[9][8] = -2.03312017085086261358222928593e-2; // a109
    a[10][0] = -9.3714243008598732571704021658e-1; // a111
    a[10][3] = 5.18637242884406370830023853209e0; // a114
    a[10][4] = 1.09143734899672957818500254654e0; // a115
    a[10][5] = -8.14978701074692612513997267357e0; // a116
    a[10][6] = -1.85200656599969598641566180701e1; // a117
    a[10][7] = 2.27394870993505042818970056734e1; // a118
    a[10][8] = 2.49360555267965238987089396762e0; // a119
    a[10][9] = -3.0467644718982195003823669022e0; // a1110
    a[11][0] = 2.27331014751653820792359768449e0; // a121
    a[11][3] = -1.05344954667372501984066689879e1; // a124
    a[11][4] = -2.00087205822486249909675718444e0; // a125
    a[11][5] = -1.79589318631187989172765950534e1; // a126
    a[11][6] = 2.79488845294199600508499808837e1; // a127
    a[11][7] = -2.85899827713502369474065508674e0; // a128
    a[11][8] = -8.87285693353062954433549289258e0; // a129
    a[11][9] = 1.23605671757943030647266201528e1; // a1210
    a[11][10] = 6.43392746015763530355970484046e-1; // a1211

    // Stage 13 = f(x + h, y1) with y1 = y0 + h (b1 k1 + ... + b12 k12).
    a[12] = [
        b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], 0.0, 0.0, 0.0,
        0.0,
    ];

    // Extra stages 14..16 of the dense output, a141..a1615.
    a[13][0] = 5.61675022830479523392909219681e-2; // a141
    a[13][6] = 2.53500210216624811088794765333e-1; // a147
    a[13][7] = -2.46239037470802489917441475441e-1; // a148
    a[13][8] = -1.24191423263816360469010140626e-1; // a149
    a[13][9] = 1.5329179827876569731206322685e-1; // a1410
    a[13][10] = 8.20105229563468988491666602057e-3; // a1411
    a[13][11] = 7.56789766054569976138603589584e-3; // a1412
    a[13][12] = -8.298e-3; // a1413
    a[14][0] = 3.18346481635021405060768473261e-2; // a151
    a[14][5] = 2.83009096723667755288322961402e-2; // a156
    a[14][6] = 5.35419883074385676223797384372e-2; // a157
    a[14][7] = -5.49237485713909884646569340306e-2; // a158
    a[14][10] = -1.08347328697249322858509316994e-4; // a1511
    a[14][11] = 3.82571090835658412954920192323e-4; // a1512
    a[14][12] = -3.40465008687404560802977114492e-4; // a1513
    a[14][13] = 1.41312443674632500278074618366e-1; // a1514
    a[15][0] = -4.28896301583791923408573538692e-1; // a161
    a[15][5] = -4.69762141536116384314449447206e0; // a166
    a[15][6] = 7.68342119606259904184240953878e0; // a167
    a[15][7] = 4.06898981839711007970213554331e0; // a168
    a[15][8] = 3.56727187455281109270669543021e-1; // a169
    a[15][12] = -1.39902416515901462129418009734e-3; // a1613
    a[15][13] = 2.9475147891527723389556272149e0; // a1614
    a[15][14] = -9.15095847217987001081870187138e0; // a1615

    // Dense-output coefficients d41..d716 (row r = 0..3 holds d4..d7).
    d[0][0] = -0.84289382761090128651353491142e+01; // d41
    d[0][5] = 0.56671495351937776962531783590e+00; // d46
    d[0][6] = -0.30689499459498916912797304727e+01; // d47
    d[0][7] = 0.23846676565120698287728149680e+01; // d48
    d[0][8] = 0.21170345824450282767155149946e+01; // d49
    d[0][9] = -0.87139158377797299206789907490e+00; // d410
    d[0][10] = 0.22404374302607882758541771650e+01; // d411
    d[0][11] = 0.63157877876946881815570249290e+00; // d412
    d[0][12] = -0.88990336451333310820698117400e-01; // d413
    d[0][13] = 0.18148505520854727256656404962e+02; // d414
    d[0][14] = -0.91946323924783554000451984436e+01; // d415
    d[0][15] = -0.44360363875948939664310572000e+01; // d416
    d[1][0] = 0.10427508642579134603413151009e+02; // d51
    d[1][5] = 0.24228349177525818288430175319e+03; // d56
    d[1][6] = 0.16520045171727028198505394887e+03; // d57
    d[1][7] = -0.37454675472269020279518312152e+03; // d58
    d[1][8] = -0.22113666853125306036270938578e+02; // d59
    d[1][9] = 0.77334326684722638389603898808e+01; // d510
    d[1][10] = -0.30674084731089398182061213626e+02; // d511
    d[1][11] = -0.93321305264302278729567221706e+01; // d512
    d[1][12] = 0.15697238121770843886131091075e+02; // d513
    d[1][13] = -0.31139403219565177677282850411e+02; // d514
    d[1][14] = -0.93529243588444783865713862664e+01; // d515
    d[1][15] = 0.35816841486394083752465898540e+02; // d516
    d[2][0] = 0.19985053242002433820987653617e+02; // d61
    d[2][5] = -0.38703730874935176555105901742e+03; // d66
    d[2][6] = -0.18917813819516756882830838328e+03; // d67
    d[2][7] = 0.52780815920542364900561016686e+03; // d68
    d[2][8] = -0.11573902539959630126141871134e+02; // d69
    d[2][9] = 0.68812326946963000169666922661e+01; // d610
    d[2][10] = -0.10006050966910838403183860980e+01; // d611
    d[2][11] = 0.77771377980534432092869265740e+00; // d612
    d[2][12] = -0.27782057523535084065932004339e+01; // d613
    d[2][13] = -0.60196695231264120758267380846e+02; // d614
    d[2][14] = 0.84320405506677161018159903784e+02; // d615
    d[2][15] = 0.11992291136182789328035130030e+02; // d616
    d[3][0] = -0.25693933462703749003312586129e+02; // d71
    d[3][5] = -0.15418974869023643374053993627e+03; // d76
    d[3][6] = -0.23152937917604549567536039109e+03; // d77
    d[3][7] = 0.35763911791061412378285349910e+03; // d78
    d[3][8] = 0.93405324183624310003907691704e+02; // d79
    d[3][9] = -0.37458323136451633156875139351e+02; // d710
    d[3][10] = 0.10409964950896230045147246184e+03; // d711
    d[3][11] = 0.29840293426660503123344363579e+02; // d712
    d[3][12] = -0.43533456590011143754432175058e+02; // d713
    d[3][13] = 0.96324553959188282948394950600e+02; // d714
    d[3][14] = -0.39177261675615439165231486172e+02; // d715
    d[3][15] = -0.14972683625798562581422125276e+03; // d716

    Dop853Tableau { c, a, b, er, bh, d }
};

#[cfg(test)]
mod tests {
    use super::{DOP853, DOP853_DENSE_STAGES, DOP853_STEP_STAGES};

    /// A rooted tree, given by the indices (into the list built by
    /// [`rooted_trees`]) of the subtrees hanging from its root, in
    /// non-increasing order, so that each tree has exactly one representation.
    struct Tree {
        order: usize,
        children: Vec<usize>,
        /// The density γ(t): γ(τ) = 1, γ([t1, …, tm]) = |t| γ(t1) ⋯ γ(tm).
        gamma: f64,
    }

    /// All rooted trees of order 1..=`max_order`, sorted by order.
    fn rooted_trees(max_order: usize) -> Vec<Tree> {
        let mut trees = vec![Tree {
            order: 1,
            children: Vec::new(),
            gamma: 1.0,
        }];
        for n in 2..=max_order {
            // A tree of order n is a root with a multiset of trees of total
            // order n − 1, all of them already in the list.
            let mut forests = Vec::new();
            forests_of(&trees, n - 1, trees.len(), &mut Vec::new(), &mut forests);
            for children in forests {
                let gamma = n as f64 * children.iter().map(|&k| trees[k].gamma).product::<f64>();
                trees.push(Tree {
                    order: n,
                    children,
                    gamma,
                });
            }
        }
        trees
    }

    /// Pushes onto `out` every non-increasing list of tree indices below
    /// `bound` (extending `current`) whose orders add up to `remaining`.
    fn forests_of(
        trees: &[Tree],
        remaining: usize,
        bound: usize,
        current: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
    ) {
        if remaining == 0 {
            out.push(current.clone());
            return;
        }
        for k in 0..bound {
            if trees[k].order <= remaining {
                current.push(k);
                forests_of(trees, remaining - trees[k].order, k + 1, current, out);
                current.pop();
            }
        }
    }

    /// `g[t][i] = Φ_i(t)` for the first `s` stages: `Φ_i(τ) = 1` and
    /// `Φ_i([t1, …, tm]) = Π_k Σ_j a_ij Φ_j(t_k)`, so that the elementary
    /// weight of a method with weights `w` is `Φ(t) = Σ_i w_i Φ_i(t)`.
    fn stage_weights(s: usize, trees: &[Tree]) -> Vec<Vec<f64>> {
        let mut g: Vec<Vec<f64>> = Vec::with_capacity(trees.len());
        for tree in trees {
            let mut v = vec![1.0; s];
            for &k in &tree.children {
                for (i, vi) in v.iter_mut().enumerate() {
                    *vi *= DOP853.a[i][..i]
                        .iter()
                        .zip(&g[k])
                        .map(|(a, gk)| a * gk)
                        .sum::<f64>();
                }
            }
            g.push(v);
        }
        g
    }

    /// For each order p (index p − 1), the largest `|Φ(t) − θ^p / γ(t)|` over
    /// the trees of order p, `Φ` being the elementary weight for `weights`.
    fn residuals_by_order(weights: &[f64], theta: f64, max_order: usize) -> Vec<f64> {
        let trees = rooted_trees(max_order);
        let g = stage_weights(weights.len(), &trees);
        let mut res = vec![0.0_f64; max_order];
        for (tree, gt) in trees.iter().zip(&g) {
            let phi: f64 = weights.iter().zip(gt).map(|(w, x)| w * x).sum();
            let exact = theta.powi(tree.order as i32) / tree.gamma;
            res[tree.order - 1] = res[tree.order - 1].max((phi - exact).abs());
        }
        res
    }

    /// Maximum of `res` over the orders `1..=p`.
    fn max_up_to(res: &[f64], p: usize) -> f64 {
        res[..p].iter().copied().fold(0.0, f64::max)
    }

    /// The weights of the dense output on the 16 stages:
    /// `y(x + θh) ≈ y0 + h Σ_j w_j(θ) k_j`, obtained by expanding `CONTD8`
    /// with `cont1 = h Σ b_j k_j`, `cont2 = h k1 − cont1`,
    /// `cont3 = cont1 − h k13 − cont2` and `cont4..7 = h Σ d[r][j] k_j`.
    fn dense_weights(theta: f64) -> [f64; DOP853_DENSE_STAGES] {
        let t = &DOP853;
        let s1 = 1.0 - theta;
        let mut w = [0.0; DOP853_DENSE_STAGES];
        for (j, wj) in w.iter_mut().enumerate() {
            let unit = |k: usize| if j == k { 1.0 } else { 0.0 };
            let ydiff = if j < DOP853_STEP_STAGES { t.b[j] } else { 0.0 };
            let bspl = unit(0) - ydiff;
            let cont3 = ydiff - unit(12) - bspl;
            let conpar = t.d[0][j] + theta * (t.d[1][j] + s1 * (t.d[2][j] + theta * t.d[3][j]));
            *wj = theta * (ydiff + s1 * (bspl + theta * (cont3 + s1 * conpar)));
        }
        w
    }

    /// One step of size `h` of the scalar ODE `y' = f(t, y)` from `(t0, y0)`,
    /// computed as in `DP86CO`; returns `y1` and the dense-output coefficients
    /// `cont0..cont7` of `dop853.f`.
    fn step(f: impl Fn(f64, f64) -> f64, t0: f64, y0: f64, h: f64) -> (f64, [f64; 8]) {
        let t = &DOP853;
        let mut k = [0.0; DOP853_DENSE_STAGES];
        for i in 0..DOP853_DENSE_STAGES {
            let incr: f64 = t.a[i][..i].iter().zip(&k).map(|(a, k)| a * k).sum();
            k[i] = f(t0 + t.c[i] * h, y0 + h * incr);
        }
        let y1 = y0 + h * t.b.iter().zip(&k).map(|(b, k)| b * k).sum::<f64>();
        let ydiff = y1 - y0;
        let bspl = h * k[0] - ydiff;
        let mut cont = [
            y0,
            ydiff,
            bspl,
            ydiff - h * k[12] - bspl,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        for (r, d) in t.d.iter().enumerate() {
            cont[4 + r] = h * d.iter().zip(&k).map(|(d, k)| d * k).sum::<f64>();
        }
        (y1, cont)
    }

    /// The continuous output of `dop853.f` (function `CONTD8`) at `x0 + θh`.
    fn contd8(cont: &[f64; 8], theta: f64) -> f64 {
        let s1 = 1.0 - theta;
        let conpar = cont[4] + theta * (cont[5] + s1 * (cont[6] + theta * cont[7]));
        cont[0] + theta * (cont[1] + s1 * (cont[2] + theta * (cont[3] + s1 * conpar)))
    }

    /// Formats numbers in scientific notation, for the test logs.
    fn sci(v: &[f64]) -> String {
        let items: Vec<String> = v.iter().map(|x| format!("{x:.2e}")).collect();
        format!("[{}]", items.join(", "))
    }

    /// Tolerance on the order conditions: the residuals observed with the
    /// transcribed coefficients are at most 5e-15, ten times smaller.
    const TOL: f64 = 5e-14;

    const THETAS: [f64; 9] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];

    #[test]
    fn tree_counts() {
        let trees = rooted_trees(9);
        let counts: Vec<usize> = (1..=9)
            .map(|p| trees.iter().filter(|t| t.order == p).count())
            .collect();
        assert_eq!(counts, [1, 1, 2, 4, 9, 20, 48, 115, 286]);
        assert_eq!(rooted_trees(8).len(), 200);
        // Spot checks of γ: γ(τ) = 1, γ([τ]) = 2; of order 8, the bushy tree
        // (root with seven leaves) has γ = 8 and the largest γ, that of the
        // tall tree, is 8!.
        assert_eq!(trees[0].gamma, 1.0);
        assert_eq!(trees[1].gamma, 2.0);
        let order8 = || trees.iter().filter(|t| t.order == 8);
        let bushy = order8().find(|t| t.children.len() == 7).unwrap();
        assert_eq!(bushy.gamma, 8.0);
        let largest = order8().map(|t| t.gamma).fold(0.0, f64::max);
        assert_eq!(largest, 40320.0);
    }

    #[test]
    fn structure_and_row_sums() {
        let t = &DOP853;
        assert_eq!(t.c[0], 0.0);
        let mut worst = 0.0_f64;
        for i in 0..DOP853_DENSE_STAGES {
            for j in i..DOP853_DENSE_STAGES {
                assert_eq!(t.a[i][j], 0.0, "a[{i}][{j}] must vanish");
            }
            let sum: f64 = t.a[i].iter().sum();
            let res = (sum - t.c[i]).abs();
            assert!(res <= 1e-14, "row {i}: sum {sum} vs c {}", t.c[i]);
            worst = worst.max(res);
        }
        println!("max |Σ_j a_ij − c_i| = {worst:.2e}");
        assert_eq!(t.a[12][..DOP853_STEP_STAGES], t.b);
        // Stages 2..5 do not enter the weights (b2 = … = b5 = 0, likewise er).
        assert!(t.b[1..5].iter().all(|&x| x == 0.0));
        assert!(t.er[1..5].iter().all(|&x| x == 0.0));
        assert!(
            t.bh.iter()
                .enumerate()
                .all(|(j, &x)| (x != 0.0) == matches!(j, 0 | 8 | 11))
        );
    }

    /// All 200 order conditions of order ≤ 8 hold for `b` on stages 1..12
    /// (observed residuals ≤ 2.2e-15); of order 9 they do not (max 2.7e-5).
    #[test]
    fn order_8_conditions() {
        let res = residuals_by_order(&DOP853.b, 1.0, 9);
        println!("b, max residual by order: {}", sci(&res));
        assert!(max_up_to(&res, 8) <= TOL);
        // The method is not of order 9.
        assert!(res[8] > 1e-6);
    }

    /// `er` is `b − b̂` for an embedded method `b̂ = b − er` of order 5: all 17
    /// conditions of order ≤ 5 hold for `b − er` (residuals ≤ 5e-15; in
    /// particular `Σ er_j = 0`), and those of order 6 do not (max 4.5e-4).
    #[test]
    fn embedded_order_5_conditions() {
        let b5: Vec<f64> = DOP853
            .b
            .iter()
            .zip(&DOP853.er)
            .map(|(b, e)| b - e)
            .collect();
        let res = residuals_by_order(&b5, 1.0, 6);
        println!("b - er, max residual by order: {}", sci(&res));
        assert!(max_up_to(&res, 5) <= TOL);
        assert!(res[5] > 1e-6);
    }

    /// `bh` (bhh1, bhh2, bhh3 = 31/127, 12675/17272, 3/136 to the printed
    /// digits) satisfies the 4 conditions of order ≤ 3 (residuals ≤ 3.6e-15),
    /// not those of order 4 (max 2.5e-2).
    #[test]
    fn embedded_order_3_conditions() {
        let res = residuals_by_order(&DOP853.bh, 1.0, 4);
        println!("bh, max residual by order: {}", sci(&res));
        assert!(max_up_to(&res, 3) <= TOL);
        assert!(res[3] > 1e-6);
    }

    /// The dense output is a continuous extension of order 7: writing it as
    /// `y0 + h Σ_j w_j(θ) k_j` over the 16 stages, `Σ_j w_j(θ) Φ_j(t) =
    /// θ^|t| / γ(t)` for all 85 trees of order ≤ 7 at θ = 0.1, …, 0.9
    /// (residuals ≤ 2.8e-15), but not for order 8 (max 1.1e-4).
    #[test]
    fn dense_output_order_7_conditions() {
        let mut worst = vec![0.0_f64; 8];
        for theta in THETAS {
            let res = residuals_by_order(&dense_weights(theta), theta, 8);
            for (w, r) in worst.iter_mut().zip(&res) {
                *w = w.max(*r);
            }
        }
        println!(
            "dense output, max residual by order over θ: {}",
            sci(&worst)
        );
        assert!(max_up_to(&worst, 7) <= TOL);
        assert!(worst[7] > 1e-6);
        // At θ = 1 the dense output reproduces y1, and its weights are b.
        let w1 = dense_weights(1.0);
        for (j, w) in w1.iter().enumerate() {
            let b = DOP853.b.get(j).copied().unwrap_or(0.0);
            assert!((w - b).abs() <= TOL, "stage {j}");
        }
    }

    #[test]
    fn dense_output_exact_for_degree_7_polynomials() {
        // y' = p(t) of degree 6: the solution is a polynomial of degree 7,
        // which an interpolant of order 7 reproduces exactly.
        let p = |t: f64| {
            1.0 - 2.0 * t + 3.0 * t.powi(2) + 0.5 * t.powi(3) - t.powi(4) + 2.0 * t.powi(5)
                - 7.0 * t.powi(6)
        };
        let exact = |t: f64| {
            2.0 + t - t.powi(2) + t.powi(3) + 0.125 * t.powi(4) - 0.2 * t.powi(5) + t.powi(6) / 3.0
                - t.powi(7)
        };
        let (t0, h) = (0.3, 0.7);
        let (y1, cont) = step(|t, _| p(t), t0, exact(t0), h);
        assert!((y1 - exact(t0 + h)).abs() <= 1e-13);
        for theta in THETAS {
            let err = (contd8(&cont, theta) - exact(t0 + theta * h)).abs();
            assert!(err <= 1e-13, "θ = {theta}: error {err:e}");
        }
        // y' = t^7 (solution t^8 / 8) is not integrated exactly by the
        // interpolant.
        let (_, cont) = step(|t, _| t.powi(7), 0.0, 0.0, 1.0);
        let err = (contd8(&cont, 0.5) - 0.5_f64.powi(8) / 8.0).abs();
        assert!(err > 1e-8, "error {err:e}");
    }

    /// Largest error of the dense output over `THETAS` after one step of size
    /// `h` from `t = 0`.
    fn dense_error(f: impl Fn(f64, f64) -> f64 + Copy, exact: impl Fn(f64) -> f64, h: f64) -> f64 {
        let (_, cont) = step(f, 0.0, exact(0.0), h);
        THETAS
            .iter()
            .map(|&theta| (contd8(&cont, theta) - exact(theta * h)).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn dense_output_convergence() {
        // The local error of an interpolant of order 7 is O(h^8): halving h
        // divides it by about 2^8 = 256 (order 6 would give 128, order 8 512).
        // The step sizes keep the errors well above rounding (> 1e-14).
        type Problem = (&'static str, fn(f64, f64) -> f64, fn(f64) -> f64, f64);
        let problems: [Problem; 2] = [
            ("y' = -2y", |_, y| -2.0 * y, |t| (-2.0 * t).exp(), 0.4),
            ("y' = y cos t", |t, y| y * t.cos(), |t| t.sin().exp(), 0.8),
        ];
        let mut failures = Vec::new();
        for (name, f, exact, h0) in problems {
            let errs: Vec<f64> = (0..4)
                .map(|k| dense_error(f, exact, h0 / f64::from(1 << k)))
                .collect();
            let ratios: Vec<f64> = errs.windows(2).map(|w| w[0] / w[1]).collect();
            println!("{name}: errors {}, ratios {ratios:.1?}", sci(&errs));
            for r in ratios {
                if !(200.0..330.0).contains(&r) {
                    failures.push(format!("{name}: ratio {r}"));
                }
            }
        }
        assert!(failures.is_empty(), "{failures:?}");
    }
}
