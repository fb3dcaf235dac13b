// pinocchio's damped-least-squares IK loop in C++, timed on posefield's 9-DOF arm.
//
//     peers_dls INPUT OUTPUT.json
//
// INPUT (written by benchmarks/peers_cpp.py) holds the arm as three spherical joints (each a
// placement relative to its parent: rotation row by row, then translation, in rig units), the
// effector's offset from the last joint, the DLS settings in cm with the rig's cm per unit, a
// few configurations to check the kinematics on, and the two target sets. The loop is the one
// of pinocchio's documented inverse-kinematics example (forwardKinematics, a Jacobian,
// J Jᵀ + λ² I solved with Eigen's LDLT, integrate), restricted to the position task (3 rows) and
// with a unit step, as benchmarks/peers_chain.py runs it from Python. Two Jacobian variants are
// timed: the example's call, for a frame (computeFrameJacobian from q, which redoes the chain's
// forward pass), and one that reuses the forward pass (computeJointJacobians on data, then
// getFrameJacobian).
//
// Each solve is timed with std::chrono::steady_clock; OUTPUT gets median and p99 µs per solve,
// mean iterations, every solve's time and error, and the last lap's hands and iterations.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#ifndef PEERS_FLAGS
#define PEERS_FLAGS "unknown"
#endif

namespace {

using Clock = std::chrono::steady_clock;
using Points = std::vector<Eigen::Vector3d>;

// ---- input -------------------------------------------------------------------------------

struct Input {
  pinocchio::Model model;
  pinocchio::FrameIndex effector = 0;
  double cm_per_unit = 1.0;
  double damping_cm = 0.0;
  double tolerance_cm = 0.0;
  int max_iterations = 0;
  int repeat = 0;
  std::vector<Eigen::VectorXd> configurations;
  Points tracked;
  Points cold;
};

// Every section starts with its keyword, so a file written for another layout fails here, at
// the word that differs, rather than being read as shifted numbers.
void expect(std::istream& in, const std::string& word) {
  std::string got;
  if (!(in >> got) || got != word) {
    throw std::runtime_error("input: expected '" + word + "', got '" + got + "'");
  }
}

template <typename T>
T read_value(std::istream& in, const std::string& word) {
  expect(in, word);
  T value{};
  if (!(in >> value)) throw std::runtime_error("input: no value after '" + word + "'");
  return value;
}

Eigen::VectorXd read_numbers(std::istream& in, Eigen::Index count) {
  Eigen::VectorXd values(count);
  for (Eigen::Index i = 0; i < count; ++i) {
    if (!(in >> values[i])) throw std::runtime_error("input: too few numbers");
  }
  return values;
}

pinocchio::SE3 read_placement(std::istream& in) {
  const Eigen::VectorXd v = read_numbers(in, 12);
  Eigen::Matrix3d rotation;
  rotation << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  return pinocchio::SE3(rotation, v.tail<3>());
}

// The arm as posefield's chain: each joint a fixed placement followed by a ball joint, the
// effector an operational frame on the last one (as PinocchioArm builds it in Python).
void read_model(std::istream& in, Input& input) {
  const int joints = read_value<int>(in, "joints");
  pinocchio::JointIndex parent = 0;
  for (int k = 0; k < joints; ++k) {
    std::string name;
    in >> name;
    const pinocchio::SE3 placement = read_placement(in);
    parent = input.model.addJoint(parent, pinocchio::JointModelSpherical(), placement, name);
  }
  expect(in, "effector");
  const pinocchio::SE3 hand(Eigen::Matrix3d::Identity(), read_numbers(in, 3));
  input.effector =
      input.model.addFrame(pinocchio::Frame("effector", parent, hand, pinocchio::OP_FRAME));
}

Points read_points(std::istream& in, const std::string& word) {
  const int count = read_value<int>(in, word);
  Points points;
  for (int i = 0; i < count; ++i) points.emplace_back(read_numbers(in, 3));
  return points;
}

Input read_input(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  Input input;
  if (read_value<int>(in, "posefield-peers-cpp") != 1) throw std::runtime_error("input: version");
  input.cm_per_unit = read_value<double>(in, "cm_per_unit");
  input.damping_cm = read_value<double>(in, "damping_cm");
  input.tolerance_cm = read_value<double>(in, "tolerance_cm");
  input.max_iterations = read_value<int>(in, "max_iterations");
  input.repeat = read_value<int>(in, "repeat");
  read_model(in, input);
  const int count = read_value<int>(in, "configurations");
  for (int i = 0; i < count; ++i) input.configurations.push_back(read_numbers(in, input.model.nq));
  input.tracked = read_points(in, "tracked");
  input.cold = read_points(in, "cold");
  return input;
}

// ---- the solver --------------------------------------------------------------------------

enum class Jacobian { FromConfiguration, FromForwardPass };

// pinocchio's example loop on the position task. Every buffer is allocated once, here, so that
// a timed solve allocates nothing (the example's loop allocates its temporaries each turn).
class Dls {
 public:
  explicit Dls(const Input& input)
      : model_(input.model),
        data_(model_),
        frame_(input.effector),
        damping2_(std::pow(input.damping_cm / input.cm_per_unit, 2)),
        tolerance_(input.tolerance_cm / input.cm_per_unit),
        max_iterations_(input.max_iterations),
        jacobian_(6, model_.nv),
        velocity_(model_.nv),
        next_(model_.nq) {
    jacobian_.setZero();
  }

  Eigen::VectorXd neutral() const { return pinocchio::neutral(model_); }

  Eigen::Vector3d hand(const Eigen::VectorXd& q) {
    pinocchio::forwardKinematics(model_, data_, q);
    return pinocchio::updateFramePlacement(model_, data_, frame_).translation();
  }

  // Moves q toward target; returns the iterations run. Same stopping rule as posefield's and
  // the Python loop's: test the error first, so a solve already within tolerance runs none.
  template <Jacobian kind>
  int solve(const Eigen::Vector3d& target, Eigen::VectorXd& q) {
    for (int iteration = 0;; ++iteration) {
      const Eigen::Vector3d error = target - hand(q);
      if (error.norm() <= tolerance_ || iteration >= max_iterations_) return iteration;
      jacobian<kind>(q);
      const auto position = jacobian_.topRows<3>();
      Eigen::Matrix3d jjt = position * position.transpose();
      jjt.diagonal().array() += damping2_;
      velocity_.noalias() = position.transpose() * jjt.ldlt().solve(error);
      pinocchio::integrate(model_, q, velocity_, next_);
      q.swap(next_);
    }
  }

 private:
  // LOCAL_WORLD_ALIGNED: the frame's velocity in world axes, so its top rows map joint
  // velocities to the hand's world velocity, the space the error is measured in.
  template <Jacobian kind>
  void jacobian(const Eigen::VectorXd& q) {
    if constexpr (kind == Jacobian::FromConfiguration) {
      pinocchio::computeFrameJacobian(model_, data_, q, frame_, pinocchio::LOCAL_WORLD_ALIGNED,
                                      jacobian_);
    } else {
      pinocchio::computeJointJacobians(model_, data_);
      pinocchio::getFrameJacobian(model_, data_, frame_, pinocchio::LOCAL_WORLD_ALIGNED, jacobian_);
    }
  }

  const pinocchio::Model& model_;
  pinocchio::Data data_;
  pinocchio::FrameIndex frame_;
  double damping2_;
  double tolerance_;
  int max_iterations_;
  pinocchio::Data::Matrix6x jacobian_;
  Eigen::VectorXd velocity_;
  Eigen::VectorXd next_;
};

// ---- timing ------------------------------------------------------------------------------

struct Result {
  std::vector<double> times_us;
  std::vector<double> errors_cm;
  std::vector<int> iterations;
  Points hands;  // the last lap's, one per target
};

void record(Result& result, Dls& dls, const Eigen::Vector3d& target, const Eigen::VectorXd& q,
            double us, int iterations, double cm_per_unit) {
  const Eigen::Vector3d hand = dls.hand(q);
  result.times_us.push_back(us);
  result.errors_cm.push_back((hand - target).norm() * cm_per_unit);
  result.iterations.push_back(iterations);
  result.hands.push_back(hand);
}

// As peers.py's measure(): tracked solves warm-start from the previous one (after one untimed
// lap of the closed path), cold ones start from the neutral configuration.
template <Jacobian kind>
Result run(Dls& dls, const Points& targets, bool warm, const Input& input) {
  Result result;
  Eigen::VectorXd q = dls.neutral();
  if (warm) {
    for (const auto& target : targets) dls.solve<kind>(target, q);
  }
  for (int lap = 0; lap < input.repeat; ++lap) {
    result.hands.clear();
    for (const auto& target : targets) {
      if (!warm) q = dls.neutral();
      const auto begin = Clock::now();
      const int iterations = dls.solve<kind>(target, q);
      const auto end = Clock::now();
      const double us = std::chrono::duration<double, std::micro>(end - begin).count();
      record(result, dls, target, q, us, iterations, input.cm_per_unit);
    }
  }
  return result;
}

// What one steady_clock pair costs here, included in every timed solve.
double clock_overhead_ns() {
  std::vector<double> pairs;
  for (int i = 0; i < 10000; ++i) {
    const auto begin = Clock::now();
    const auto end = Clock::now();
    pairs.push_back(std::chrono::duration<double, std::nano>(end - begin).count());
  }
  std::nth_element(pairs.begin(), pairs.begin() + pairs.size() / 2, pairs.end());
  return pairs[pairs.size() / 2];
}

// ---- output ------------------------------------------------------------------------------

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Nearest rank, numpy's percentile(method="inverted_cdf"): peers_cpp.py uses the same.
double percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * values.size()));
  return values[std::max<size_t>(rank, 1) - 1];
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

std::string point(const Eigen::Vector3d& p) {
  return "[" + number(p.x()) + ", " + number(p.y()) + ", " + number(p.z()) + "]";
}

std::string integer(int value) { return std::to_string(value); }

template <typename T, typename Format>
std::string list(const std::vector<T>& values, Format format) {
  std::string out = "[";
  for (size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + format(values[i]);
  return out + "]";
}

struct Stats {
  double median_us, p99_us, mean_iterations, median_error_cm, max_error_cm;
};

Stats stats(const Result& r) {
  const double iterations = std::accumulate(r.iterations.begin(), r.iterations.end(), 0.0);
  return {median(r.times_us), percentile(r.times_us, 99), iterations / r.iterations.size(),
          median(r.errors_cm), *std::max_element(r.errors_cm.begin(), r.errors_cm.end())};
}

std::string summary(const Result& r) {
  const Stats s = stats(r);
  const std::vector<int> last_lap(r.iterations.end() - static_cast<std::ptrdiff_t>(r.hands.size()),
                                  r.iterations.end());
  return "{\"solves\": " + integer(static_cast<int>(r.times_us.size())) +
         ", \"median_us\": " + number(s.median_us) + ", \"p99_us\": " + number(s.p99_us) +
         ", \"mean_iterations\": " + number(s.mean_iterations) +
         ", \"median_error_cm\": " + number(s.median_error_cm) +
         ", \"max_error_cm\": " + number(s.max_error_cm) +
         ", \"last_lap_iterations\": " + list(last_lap, integer) +
         ", \"last_lap_hands\": " + list(r.hands, point) +
         ", \"times_us\": " + list(r.times_us, number) +
         ", \"errors_cm\": " + list(r.errors_cm, number) + "}";
}

void print(const std::string& name, const char* set, const Result& r) {
  const Stats s = stats(r);
  std::printf("%-10s %-8s median %7.3f µs  p99 %7.3f µs  iterations %5.2f  median error %.2e cm\n",
              name.c_str(), set, s.median_us, s.p99_us, s.mean_iterations, s.median_error_cm);
}

template <Jacobian kind>
std::string variant(Dls& dls, const Input& input, const std::string& name) {
  const Result tracked = run<kind>(dls, input.tracked, true, input);
  const Result cold = run<kind>(dls, input.cold, false, input);
  print(name, "tracked", tracked);
  print(name, "cold", cold);
  return "\"" + name + "\": {\"tracked\": " + summary(tracked) + ", \"cold\": " + summary(cold) +
         "}";
}

std::string kinematics(Dls& dls, const Input& input) {
  Points hands;
  for (const auto& q : input.configurations) hands.push_back(dls.hand(q));
  return "\"neutral_hand\": " + point(dls.hand(dls.neutral())) +
         ", \"configuration_hands\": " + list(hands, point);
}

// What was timed: pinocchio's version, the compiler, the flags CMake passed.
std::string build_info() {
  return "{\"pinocchio\": \"" PINOCCHIO_VERSION "\", \"compiler\": \"" __VERSION__
         "\", \"flags\": \"" PEERS_FLAGS "\"";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " INPUT OUTPUT.json\n";
    return 2;
  }
  try {
    const Input input = read_input(argv[1]);
    Dls dls(input);
    const double overhead = clock_overhead_ns();
    const std::string head = build_info() + ", \"clock_overhead_ns\": " + number(overhead) + ", " +
                             kinematics(dls, input);
    const std::string from_q = variant<Jacobian::FromConfiguration>(dls, input, "from_q");
    const std::string reused = variant<Jacobian::FromForwardPass>(dls, input, "fk_reused");
    std::ofstream out(argv[2]);
    out << head << ", \"variants\": {" << from_q << ", " << reused << "}}\n";
    if (!out.flush()) throw std::runtime_error(std::string("cannot write ") + argv[2]);
    std::printf("steady_clock pair: %.1f ns (inside every timed solve)\n", overhead);
  } catch (const std::exception& e) {
    std::cerr << "peers_dls: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
