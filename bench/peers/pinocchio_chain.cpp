// Pinocchio on lagrangen's N-link pendulum (family::n_link_pendulum): N
// uniform rods in the x-y plane, revolute joints about z, gravity along -y,
// rod i of mass m_i and length l_i with its CG at its middle and
// J_i = m_i l_i^2 / 12.
//
// lagrangen's coordinates are absolute angles theta_i from the downward
// vertical; Pinocchio's are relative joint angles, q_1 = theta_1 and
// q_i = theta_i - theta_(i-1). With the zero configuration of a rod pointing
// along -y the two agree at q = theta = 0. The state maps by D (lower
// bidiagonal, 1 on the diagonal and -1 below): q = D theta,
// qdot = D thetadot, qddot = D thetaddot; the torque tau1 on theta_1 is the
// joint torque of joint 1, and M_abs = D^T M_rel D.
//
//   pinocchio_chain N check          reads "K" then K lines of theta thetadot tau1 (2N + 1
//                                    numbers, parameters m_i, l_i from argv or 1), prints per
//                                    line thetaddot (N numbers) then M_abs (N*N, row-major)
//   pinocchio_chain N bench CALLS RUNS
//                                    ns per call of aba, crba and computeABADerivatives
//                                    over 256 random states, RUNS times
//
// Masses and lengths: "m=..,..", "l=..,.." after N (default all 1), g = 9.81.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;

static std::vector<double> list(const char* s, int n) {
    std::vector<double> v;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(std::atof(item.c_str()));
    if ((int)v.size() != n) {
        std::fprintf(stderr, "expected %d values, got %zu\n", n, v.size());
        std::exit(2);
    }
    return v;
}

static pin::Model chain(int n, const std::vector<double>& m, const std::vector<double>& l) {
    pin::Model model;
    model.gravity.linear(Eigen::Vector3d(0.0, -9.81, 0.0));
    pin::JointIndex parent = 0;
    for (int i = 0; i < n; ++i) {
        // Joint i at the end of rod i-1 (the origin for the first).
        pin::SE3 placement = pin::SE3::Identity();
        if (i > 0) placement.translation() = Eigen::Vector3d(0.0, -l[i - 1], 0.0);
        parent = model.addJoint(parent, pin::JointModelRZ(), placement, "joint" + std::to_string(i + 1));
        // A thin rod along -y: CG at its middle, inertia m l^2/12 about z (and x).
        Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
        inertia(0, 0) = m[i] * l[i] * l[i] / 12.0;
        inertia(2, 2) = m[i] * l[i] * l[i] / 12.0;
        model.appendBodyToJoint(parent, pin::Inertia(m[i], Eigen::Vector3d(0.0, -l[i] / 2.0, 0.0), inertia));
    }
    return model;
}

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: pinocchio_chain N check|bench [CALLS RUNS] [m=..] [l=..]\n");
        return 2;
    }
    const int n = std::atoi(argv[1]);
    const std::string mode = argv[2];
    std::vector<double> m(n, 1.0), l(n, 1.0);
    for (int a = 3; a < argc; ++a) {
        if (std::strncmp(argv[a], "m=", 2) == 0) m = list(argv[a] + 2, n);
        if (std::strncmp(argv[a], "l=", 2) == 0) l = list(argv[a] + 2, n);
    }
    pin::Model model = chain(n, m, l);
    pin::Data data(model);
    Eigen::MatrixXd d = Eigen::MatrixXd::Identity(n, n);
    for (int i = 1; i < n; ++i) d(i, i - 1) = -1.0;

    if (mode == "check") {
        int k = 0;
        std::cin >> k;
        std::cout.precision(17);
        for (int s = 0; s < k; ++s) {
            Eigen::VectorXd th(n), thd(n);
            double tau1 = 0.0;
            for (int i = 0; i < n; ++i) std::cin >> th[i];
            for (int i = 0; i < n; ++i) std::cin >> thd[i];
            std::cin >> tau1;
            Eigen::VectorXd q = d * th, v = d * thd, tau = Eigen::VectorXd::Zero(n);
            tau[0] = tau1;
            Eigen::VectorXd a = pin::aba(model, data, q, v, tau);
            // thetaddot = D^-1 qddot: the running sum.
            Eigen::VectorXd thdd(n);
            double acc = 0.0;
            for (int i = 0; i < n; ++i) thdd[i] = (acc += a[i]);
            pin::crba(model, data, q);
            Eigen::MatrixXd mr = data.M.selfadjointView<Eigen::Upper>();
            Eigen::MatrixXd ma = d.transpose() * mr * d;
            for (int i = 0; i < n; ++i) std::cout << thdd[i] << (i + 1 < n ? " " : "");
            for (int i = 0; i < n * n; ++i) std::cout << " " << ma(i / n, i % n);
            std::cout << "\n";
        }
        return 0;
    }
    if (mode != "bench" || argc < 5) {
        std::fprintf(stderr, "usage: pinocchio_chain N bench CALLS RUNS\n");
        return 2;
    }
    const long calls = std::atol(argv[3]);
    const int runs = std::atoi(argv[4]);
    std::mt19937_64 rng(0x5eed);
    std::uniform_real_distribution<double> uq(-1.0, 1.0), uv(-2.0, 2.0), uu(-0.1, 0.1);
    const int states = 256;
    std::vector<Eigen::VectorXd> qs, vs, taus;
    for (int s = 0; s < states; ++s) {
        Eigen::VectorXd th(n), thd(n), tau = Eigen::VectorXd::Zero(n);
        for (int i = 0; i < n; ++i) th[i] = uq(rng), thd[i] = uv(rng);
        tau[0] = uu(rng);
        qs.push_back(d * th);
        vs.push_back(d * thd);
        taus.push_back(tau);
    }
    const long reps = calls / states > 0 ? calls / states : 1;
    auto time = [&](const char* name, auto&& f) {
        std::printf("%s", name);
        for (int r = 0; r < runs; ++r) {
            auto t0 = std::chrono::steady_clock::now();
            for (long k = 0; k < reps; ++k)
                for (int s = 0; s < states; ++s) f(s);
            double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
            std::printf(" %.3f", ns / (double)(reps * states));
        }
        std::printf("\n");
    };
    double sink = 0.0;
    time("aba", [&](int s) { sink += pin::aba(model, data, qs[s], vs[s], taus[s])[n - 1]; });
    time("crba", [&](int s) { sink += pin::crba(model, data, qs[s])(0, n - 1); });
    time("computeABADerivatives", [&](int s) {
        pin::computeABADerivatives(model, data, qs[s], vs[s], taus[s]);
        sink += data.ddq_dq(n - 1, 0);
    });
    std::printf("calls_per_run %ld\nsink %g\n", reps * states, sink);
    return 0;
}
