// Pinocchio C++ baseline: M (crba), C (computeCoriolisMatrix) and G (computeGeneralizedGravity)
// of the UWML leg of docs/conventions.md, header-only against the headers that PyPI's `pin` ships.
//
// Why this shape: the uwml figure it is compared with (crates/uwml_core/benches) evaluates the
// same three quantities for the same leg from varying (q, dq), so both sides pay for a fresh
// configuration each call and neither can constant-fold. The model is checked against the
// reference values of docs/conventions.md before any timing: a fast wrong model proves nothing.
//
// Output: one JSON object on stdout, medians in ns per call over many repeats.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Clock = std::chrono::steady_clock;

static Eigen::Matrix3d rx(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
static Eigen::Matrix3d rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Standard (distal) D-H with offsets; joint i turns about z_{i-1}; link i's inertia is given in
// frame {i} = J_i * Tx(a_i) * Rx(alpha_i). Same construction as bench/pin_leg.py.
static pin::Model build_leg() {
  const double a[3] = {0.0, 0.66, 0.85};
  const double alpha[3] = {M_PI / 2, 0.0, 0.0};
  const double offset[3] = {M_PI / 2, 0.0, -M_PI / 2};
  const double mass[3] = {10.758, 19.261, 10.375};
  const double com[3][3] = {{0.0, 0.001, -0.017}, {-0.154, 0.0, -0.014}, {-0.391, 0.0, -0.045}};
  const double inr[3][3] = {{0.044, 0.039, 0.032}, {0.135, 1.455, 1.375}, {0.138, 2.437, 2.327}};
  pin::Model model;
  model.gravity = pin::Motion(Eigen::Vector3d(0, 0, -9.81), Eigen::Vector3d::Zero());
  pin::JointIndex parent = 0;
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix3d rot = (i == 0) ? rz(offset[0]) : Eigen::Matrix3d(rx(alpha[i - 1]) * rz(offset[i]));
    Eigen::Vector3d trans = (i == 0) ? Eigen::Vector3d::Zero() : Eigen::Vector3d(a[i - 1], 0, 0);
    pin::JointIndex jid =
        model.addJoint(parent, pin::JointModelRZ(), pin::SE3(rot, trans), "j" + std::to_string(i + 1));
    Eigen::Matrix3d r = rx(alpha[i]);
    Eigen::Vector3d c = Eigen::Vector3d(a[i], 0, 0) + r * Eigen::Vector3d(com[i][0], com[i][1], com[i][2]);
    Eigen::Matrix3d I = r * Eigen::Vector3d(inr[i][0], inr[i][1], inr[i][2]).asDiagonal() * r.transpose();
    model.appendBodyToJoint(jid, pin::Inertia(mass[i], c, I), pin::SE3::Identity());
    parent = jid;
  }
  return model;
}

static int check(const pin::Model &model) {
  pin::Data data(model);
  Eigen::Vector3d q(0.294, 0.158, -0.105);
  Eigen::VectorXd g = pin::computeGeneralizedGravity(model, data, q);
  pin::crba(model, data, q);
  const auto &m = data.M;
  bool ok = std::fabs(g[0]) < 2e-3 && std::fabs(g[1] - 163.230) < 2e-3 && std::fabs(g[2] - 2.4748) < 2e-3 &&
            std::fabs(m(0, 0) - 11.1855) < 2e-4 && std::fabs(m(1, 1) - 14.6799) < 2e-4 &&
            std::fabs(m(2, 2) - 4.5128) < 2e-4 && std::fabs(m(1, 2) - 4.1834) < 2e-4;
  if (!ok) {
    std::fprintf(stderr, "model check failed: G=(%g %g %g) M11=%g M22=%g M33=%g M23=%g\n", g[0], g[1], g[2],
                 m(0, 0), m(1, 1), m(2, 2), m(1, 2));
    return 1;
  }
  return 0;
}

struct Inputs {
  std::vector<Eigen::Vector3d> q, dq;
};

static volatile double g_sink;  // keeps every result live

// Median (and min) ns per call over `repeats` batches of `batch` calls; inputs cycle through
// 64 configurations so neither branch prediction nor constant folding can cheat.
template <class F>
static void time_it(const char *name, F f, const Inputs &in, int repeats, int batch, bool last) {
  std::vector<double> per;
  per.reserve(repeats);
  double sink = 0;
  for (int w = 0; w < batch; ++w) sink += f(in.q[w & 63], in.dq[w & 63]);  // warm-up
  for (int r = 0; r < repeats; ++r) {
    auto t0 = Clock::now();
    for (int k = 0; k < batch; ++k) sink += f(in.q[k & 63], in.dq[k & 63]);
    auto t1 = Clock::now();
    per.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
  }
  g_sink = sink;
  std::sort(per.begin(), per.end());
  std::printf("    \"%s\": {\"median_ns\": %.2f, \"min_ns\": %.2f, \"p90_ns\": %.2f, \"repeats\": %d, \"batch\": %d}%s\n",
              name, per[per.size() / 2], per.front(), per[per.size() * 9 / 10], repeats, batch, last ? "" : ",");
}

// `pinocchio_leg [REPEATS [BATCH]]` times every figure and prints JSON;
// `pinocchio_leg --count FIGURE N` runs N calls of one figure untimed, for callgrind's
// instruction counts (bench/run_all.py differences two N, as for uwml's benches/icount.rs).
int main(int argc, char **argv) {
  const bool count = argc > 1 && std::string(argv[1]) == "--count";
  // `--time FIGURE [REPEATS [BATCH]]`: one figure, the same loop, one JSON line (for pairing
  // with uwml's `icount --time FIGURE`).
  const bool time_one = argc > 2 && std::string(argv[1]) == "--time";
  int repeats = (!count && argc > 1) ? std::atoi(argv[1]) : 301;
  int batch = (!count && argc > 2) ? std::atoi(argv[2]) : 2000;
  pin::Model model = build_leg();
  if (check(model)) return 1;
  pin::Data data(model);
  Inputs in;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 64; ++i) {
    in.q.emplace_back(0.3 + 0.3 * u(rng), 0.3 + 0.3 * u(rng), -0.2 + 0.3 * u(rng));
    in.dq.emplace_back(u(rng), u(rng), u(rng));
  }
  auto crba = [&](const Eigen::Vector3d &q, const Eigen::Vector3d &) {
    pin::crba(model, data, q);
    return data.M(0, 0) + data.M(1, 2);
  };
  auto cor = [&](const Eigen::Vector3d &q, const Eigen::Vector3d &dq) {
    pin::computeCoriolisMatrix(model, data, q, dq);
    return data.C(0, 1) + data.C(2, 2);
  };
  auto grav = [&](const Eigen::Vector3d &q, const Eigen::Vector3d &) {
    pin::computeGeneralizedGravity(model, data, q);
    return data.g[1];
  };
  auto mcg = [&](const Eigen::Vector3d &q, const Eigen::Vector3d &dq) {
    pin::crba(model, data, q);
    pin::computeCoriolisMatrix(model, data, q, dq);
    pin::computeGeneralizedGravity(model, data, q);
    return data.M(0, 0) + data.C(0, 1) + data.g[1];
  };
  // What a controller actually needs is C(q,dq)*dq, not C itself: Pinocchio's cheapest route to
  // M and C*dq + G is crba + nonLinearEffects (one RNEA pass with ddq = 0).
  auto m_nle = [&](const Eigen::Vector3d &q, const Eigen::Vector3d &dq) {
    pin::crba(model, data, q);
    pin::nonLinearEffects(model, data, q, dq);
    return data.M(0, 0) + data.nle[1];
  };
  if (time_one) {
    const std::string fig = argv[2];
    const int reps = argc > 3 ? std::atoi(argv[3]) : 301;
    const int bat = argc > 4 ? std::atoi(argv[4]) : 2000;
    std::printf("{\"figure\": \"%s\", \"result\": {\n", fig.c_str());
    if (fig == "crba") time_it("crba", crba, in, reps, bat, true);
    else if (fig == "coriolis_matrix") time_it("coriolis_matrix", cor, in, reps, bat, true);
    else if (fig == "gravity") time_it("gravity", grav, in, reps, bat, true);
    else if (fig == "mcg") time_it("mcg", mcg, in, reps, bat, true);
    else if (fig == "m_nle") time_it("m_nle", m_nle, in, reps, bat, true);
    else {
      std::fprintf(stderr, "unknown figure %s\n", fig.c_str());
      return 2;
    }
    std::printf("}}\n");
    return 0;
  }
  if (count) {
    if (argc < 4) {
      std::fprintf(stderr, "usage: pinocchio_leg --count FIGURE N\n");
      return 2;
    }
    const std::string fig = argv[2];
    const long n = std::atol(argv[3]);
    double sink = 0;
    for (long k = 0; k < n; ++k) {
      const auto &q = in.q[k & 63];
      const auto &dq = in.dq[k & 63];
      if (fig == "crba") sink += crba(q, dq);
      else if (fig == "coriolis_matrix") sink += cor(q, dq);
      else if (fig == "gravity") sink += grav(q, dq);
      else if (fig == "mcg") sink += mcg(q, dq);
      else if (fig == "m_nle") sink += m_nle(q, dq);
      else {
        std::fprintf(stderr, "unknown figure %s\n", fig.c_str());
        return 2;
      }
    }
    g_sink = sink;
    std::printf("%s %ld checksum %g\n", fig.c_str(), n, sink);
    return 0;
  }
  std::printf("{\n  \"library\": \"pinocchio\",\n  \"version\": \"%s\",\n  \"compiler\": \"g++ %s\",\n",
              PINOCCHIO_VERSION, __VERSION__);
  std::printf("  \"model_check\": \"docs/conventions.md reference values at q=(0.294,0.158,-0.105) matched\",\n");
  std::printf("  \"figures\": {\n");
  time_it("crba", crba, in, repeats, batch, false);
  time_it("coriolis_matrix", cor, in, repeats, batch, false);
  time_it("gravity", grav, in, repeats, batch, false);
  time_it("mcg", mcg, in, repeats, batch, false);
  time_it("m_nle", m_nle, in, repeats, batch, true);
  std::printf("  }\n}\n");
  return 0;
}
