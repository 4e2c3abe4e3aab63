// bench/pinocchio: Pinocchio's C++ algorithms and MuJoCo's mj_forward on a robot, timed.
//
//   bench pin MODEL N REPS    pinocchio::aba (local and world conventions), crba, rnea (free-flyer root), N evaluations
//                             per repetition, REPS repetitions; MODEL is the text file that
//                             compare.py writes from the model Pinocchio's Python URDF parser
//                             builds (the joints, their placements and the inertias; PyPI's
//                             `pin` ships no urdfdom headers for the C++ parser)
//   bench mj MJCF N REPS      mj_forward of the MJCF (its free joint, rotors as motors)
//
// Each evaluation takes the next of 64 random states (positions, velocities, torques;
// drawn once, seed fixed), so that no result can be reused. Prints one line per algorithm
// and repetition: `name ns_per_evaluation`, and a checksum of the results (so that the
// compiler cannot drop the work). With REPS = 0 it runs N evaluations of each algorithm
// once and prints nothing timed: the instruction counts of callgrind are taken that way
// (two values of N, the difference divided by the difference of N).
//
// Built by bench/pinocchio/run with g++ -O3 from the headers and libraries of PyPI's `pin`
// (cmeel.prefix/include, lib) and `mujoco` (mujoco/include, libmujoco.so).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <pinocchio/algorithm/model.hpp>
#include <cmath>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <mujoco/mujoco.h>

namespace {

constexpr int kStates = 64;

double checksum = 0.0;

// Runs `fn(k)` for k = 0..n-1, `reps` times, and prints ns per call of each repetition.
void timed(const char* name, long n, int reps, const std::function<void(long)>& fn) {
  if (reps == 0) {
    for (long k = 0; k < n; ++k) fn(k);
    return;
  }
  for (long k = 0; k < n / 10 + 1; ++k) fn(k);  // warm-up
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < n; ++k) fn(k);
    auto t1 = std::chrono::steady_clock::now();
    double ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / double(n);
    std::printf("%s %.3f\n", name, ns);
  }
}

// A joint model from the short name of Pinocchio's Python (`JointModelRZ`, ...).
pinocchio::JointIndex add_joint(pinocchio::Model& model, pinocchio::JointIndex parent,
                                const std::string& type, const Eigen::Vector3d& axis,
                                const pinocchio::SE3& placement, const std::string& name) {
  using namespace pinocchio;
  if (type == "JointModelRX") return model.addJoint(parent, JointModelRX(), placement, name);
  if (type == "JointModelRY") return model.addJoint(parent, JointModelRY(), placement, name);
  if (type == "JointModelRZ") return model.addJoint(parent, JointModelRZ(), placement, name);
  if (type == "JointModelRevoluteUnaligned")
    return model.addJoint(parent, JointModelRevoluteUnaligned(axis), placement, name);
  if (type == "JointModelRUBX") return model.addJoint(parent, JointModelRUBX(), placement, name);
  if (type == "JointModelRUBY") return model.addJoint(parent, JointModelRUBY(), placement, name);
  if (type == "JointModelRUBZ") return model.addJoint(parent, JointModelRUBZ(), placement, name);
  if (type == "JointModelRevoluteUnboundedUnaligned")
    return model.addJoint(parent, JointModelRevoluteUnboundedUnaligned(axis), placement, name);
  if (type == "JointModelPX") return model.addJoint(parent, JointModelPX(), placement, name);
  if (type == "JointModelPY") return model.addJoint(parent, JointModelPY(), placement, name);
  if (type == "JointModelPZ") return model.addJoint(parent, JointModelPZ(), placement, name);
  if (type == "JointModelPrismaticUnaligned")
    return model.addJoint(parent, JointModelPrismaticUnaligned(axis), placement, name);
  std::fprintf(stderr, "error: joint type %s is not supported by this bench\n", type.c_str());
  std::exit(2);
}

// The model file: a line `joints N`, then per joint after the free flyer
// `name parent type ax ay az R(9, row-major) p(3)`, then per joint (free flyer first)
// `inertia m cx cy cz Ixx Ixy Iyy Ixz Iyz Izz` (about the centre of mass).
bool read_model(const char* path, pinocchio::Model& model) {
  std::FILE* f = std::fopen(path, "r");
  if (!f) return false;
  int nj = 0;
  if (std::fscanf(f, " joints %d", &nj) != 1) return false;
  model.addJoint(0, pinocchio::JointModelFreeFlyer(), pinocchio::SE3::Identity(), "root_joint");
  for (int j = 0; j < nj; ++j) {
    char name[256], type[128];
    unsigned long parent = 0;
    double a[3], r[9], p[3];
    if (std::fscanf(f, " %255s %lu %127s", name, &parent, type) != 3) return false;
    for (double& x : a) std::fscanf(f, "%lf", &x);
    for (double& x : r) std::fscanf(f, "%lf", &x);
    for (double& x : p) std::fscanf(f, "%lf", &x);
    Eigen::Matrix3d rot;
    rot << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    add_joint(model, parent, type, Eigen::Vector3d(a[0], a[1], a[2]),
              pinocchio::SE3(rot, Eigen::Vector3d(p[0], p[1], p[2])), name);
  }
  for (int j = 1; j <= nj + 1; ++j) {
    double m, c[3], in[6];
    if (std::fscanf(f, " inertia %lf %lf %lf %lf", &m, &c[0], &c[1], &c[2]) != 4) return false;
    for (double& x : in) std::fscanf(f, "%lf", &x);
    Eigen::Matrix3d full;
    full << in[0], in[1], in[3], in[1], in[2], in[4], in[3], in[4], in[5];
    pinocchio::Symmetric3 sym(full);
    model.appendBodyToJoint(j, pinocchio::Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]), sym),
                            pinocchio::SE3::Identity());
  }
  std::fclose(f);
  return true;
}

int run_pinocchio(const char* path, long n, int reps, const std::string& only) {
  pinocchio::Model model;
  if (!read_model(path, model)) {
    std::fprintf(stderr, "error: %s: not a model file of compare.py\n", path);
    return 2;
  }
  model.gravity.linear(Eigen::Vector3d(0, 0, -9.81));
  pinocchio::Data data(model);
  std::srand(7);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<Eigen::VectorXd> qs, vs, taus;
  Eigen::VectorXd lo = Eigen::VectorXd::Constant(model.nq, -1.0);
  Eigen::VectorXd hi = Eigen::VectorXd::Constant(model.nq, 1.0);
  for (int k = 0; k < kStates; ++k) {
    Eigen::VectorXd q = pinocchio::randomConfiguration(model, lo, hi);
    Eigen::VectorXd v(model.nv), tau(model.nv);
    for (int i = 0; i < model.nv; ++i) v[i] = 2.0 * uni(rng);
    for (int i = 0; i < model.nv; ++i) tau[i] = uni(rng);
    qs.push_back(q);
    vs.push_back(v);
    taus.push_back(tau);
  }
  std::fprintf(stderr, "pinocchio %s: nq %d, nv %d\n", path, model.nq, model.nv);
  if (only.empty() || only == "aba")
    timed("pinocchio_aba", n, reps, [&](long k) {
      int i = k % kStates;
      pinocchio::aba(model, data, qs[i], vs[i], taus[i]);
      checksum += data.ddq[0];
    });
  // The same algorithm in the world convention (the spatial quantities in W).
  if (only.empty() || only == "aba_world")
    timed("pinocchio_aba_world", n, reps, [&](long k) {
      int i = k % kStates;
      pinocchio::aba(model, data, qs[i], vs[i], taus[i], pinocchio::Convention::WORLD);
      checksum += data.ddq[0];
    });
  if (only.empty() || only == "crba")
    timed("pinocchio_crba", n, reps, [&](long k) {
      int i = k % kStates;
      pinocchio::crba(model, data, qs[i]);
      checksum += data.M(0, 0);
    });
  if (only.empty() || only == "rnea")
    timed("pinocchio_rnea", n, reps, [&](long k) {
      int i = k % kStates;
      pinocchio::rnea(model, data, qs[i], vs[i], taus[i]);
      checksum += data.tau[0];
    });
  return 0;
}

int run_mujoco(const char* mjcf, long n, int reps) {
  char err[1000] = "";
  mjModel* m = mj_loadXML(mjcf, nullptr, err, sizeof err);
  if (!m) {
    std::fprintf(stderr, "error: %s: %s\n", mjcf, err);
    return 2;
  }
  mjData* d = mj_makeData(m);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<std::vector<double>> qpos(kStates), qvel(kStates), ctrl(kStates);
  for (int k = 0; k < kStates; ++k) {
    qpos[k].resize(m->nq);
    qvel[k].resize(m->nv);
    ctrl[k].resize(m->nu);
    for (auto& x : qpos[k]) x = uni(rng);
    double nq = 0;
    for (int i = 3; i < 7; ++i) nq += qpos[k][i] * qpos[k][i];
    for (int i = 3; i < 7; ++i) qpos[k][i] /= std::sqrt(nq);
    for (auto& x : qvel[k]) x = 2.0 * uni(rng);
    for (auto& x : ctrl[k]) x = 3.0 + uni(rng);
  }
  std::fprintf(stderr, "mujoco %s %s: nq %d, nv %d, nu %d\n", mj_versionString(), mjcf, m->nq,
               m->nv, m->nu);
  timed("mujoco_mj_forward", n, reps, [&](long k) {
    int i = k % kStates;
    std::memcpy(d->qpos, qpos[i].data(), sizeof(double) * m->nq);
    std::memcpy(d->qvel, qvel[i].data(), sizeof(double) * m->nv);
    std::memcpy(d->ctrl, ctrl[i].data(), sizeof(double) * m->nu);
    mj_forward(m, d);
    checksum += d->qacc[0];
  });
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: bench pin URDF N REPS [aba|aba_world|crba|rnea] | bench mj MJCF N REPS\n");
    return 2;
  }
  std::string what = argv[1];
  long n = std::atol(argv[3]);
  int reps = std::atoi(argv[4]);
  std::string only = argc > 5 ? argv[5] : "";
  int rc = 2;
  if (what == "pin") rc = run_pinocchio(argv[2], n, reps, only);
  if (what == "mj") rc = run_mujoco(argv[2], n, reps);
  std::fprintf(stderr, "checksum %.17g\n", checksum);
  return rc;
}
