// The C++ wrapper under GoogleTest: a figure-eight of one state in each mode (written for tests/test_ffi.py to
// compare with Python's Solver), bad input, use after move or reset, and threads. Where the test
// data is, environment variables say (tests/test_ffi.py sets them; a missing one fails):
// POSEFIELD_TEST_DB_ONE, POSEFIELD_TEST_DB_THREE, POSEFIELD_TEST_CHARACTER, POSEFIELD_TEST_OUT.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <thread>

#include "posefield.hpp"

namespace {

std::string env(const char* name) {
    const char* value = std::getenv(name);
    if (value == nullptr || *value == '\0') throw std::runtime_error(std::string(name) + " is not set");
    return value;
}

// Three effectors in full body (the rig's settings) with the free root (the state's own).
const char* kThreeRig = R"({"effectors": ["right_hand", "left_hand", "head"], "full_body": true})";
const char* kThreeOwn = R"({"free_root": true})";

template <class T>
void put(std::ofstream& out, const T* values, size_t n) {
    out.write(reinterpret_cast<const char*>(values), static_cast<std::streamsize>(n * sizeof(T)));
}

/// The figure-eight of bindings/c/figure8.c, written in its format.
void figure_eight(const std::string& db_path, const std::string& rig_settings, const std::string& own_settings,
                  const std::string& out_path) {
    std::ifstream file(db_path, std::ios::binary);
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    posefield::Database db = posefield::Database::from_bytes(bytes);
    posefield::Character character = posefield::Character::load(env("POSEFIELD_TEST_CHARACTER"));
    posefield::Rig rig(db, &character, rig_settings);
    posefield::States solver(rig, 1, "apf", own_settings);
    const uint32_t frames = 90, joints = rig.joint_count(), effectors = rig.effector_count();
    const double cm = character.cm_per_unit();
    const size_t up = character.up_axis() == posefield::UpAxis::Z ? 2 : 1;
    std::vector<double> start = solver.effector_positions(), targets(3 * effectors);
    std::ofstream out(out_path, std::ios::binary);
    const uint32_t header[4] = {1, frames, joints, effectors};
    out.write("PFF8", 4);
    put(out, header, 4);
    for (uint32_t f = 0; f < frames; f++) {
        double t = 6.283185307179586 * f / frames;
        for (size_t k = 0; k < effectors; k++) {
            double phase = t + static_cast<double>(k);
            std::copy(&start[3 * k], &start[3 * k] + 3, &targets[3 * k]);
            targets[3 * k] += 12.0 * std::sin(phase) / cm;
            targets[3 * k + up] += 8.0 * std::sin(2.0 * phase) / cm;
        }
        solver.step(targets);
        posefield::StepReport r = solver.report();
        std::vector<double> rotations = solver.rotations(), transforms = solver.transforms(posefield::Space::World),
                            residuals = solver.residuals();
        const double report[6] = {double(r.iterations), r.residual_cm, double(r.reached), double(r.candidates),
                                  r.orientation_error_deg, r.look_at_error_deg};
        put(out, targets.data(), targets.size());
        put(out, rotations.data(), rotations.size());
        put(out, transforms.data(), transforms.size());
        put(out, residuals.data(), residuals.size());
        put(out, report, 6);
    }
    ASSERT_TRUE(out.good());
}

/// `f` throws posefield::Error of `status` whose message says `says`.
template <class F>
void expect_error(F f, posefield::Status status, const std::string& says) {
    try {
        f();
        ADD_FAILURE() << "no exception; expected one saying '" << says << "'";
    } catch (const posefield::Error& e) {
        EXPECT_EQ(e.status(), status) << e.what();
        EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
}

}  // namespace

TEST(Figure8, OneEffectorWritesEveryFrame) {
    figure_eight(env("POSEFIELD_TEST_DB_ONE"), "", "", env("POSEFIELD_TEST_OUT") + "/cpp_one.bin");
}

TEST(Figure8, ThreeEffectorsFullBodyFreeRootWritesEveryFrame) {
    figure_eight(env("POSEFIELD_TEST_DB_THREE"), kThreeRig, kThreeOwn, env("POSEFIELD_TEST_OUT") + "/cpp_three.bin");
}

TEST(BadInput, NullHandlesAreAStatusThroughTheCAbi) {
    size_t n = 0;
    EXPECT_EQ(posefield_states_sizes(nullptr, &n, nullptr, nullptr), POSEFIELD_STATUS_NULL_POINTER);
    EXPECT_NE(posefield::detail::last_error().find("states is null"), std::string::npos);
    EXPECT_EQ(posefield_rig_sizes(nullptr, &n, nullptr), POSEFIELD_STATUS_NULL_POINTER);
    EXPECT_NE(posefield::detail::last_error().find("rig is null"), std::string::npos);
}

TEST(BadInput, WrongLengthsAndNanChangeNothing) {
    posefield::Database db = posefield::Database::load(env("POSEFIELD_TEST_DB_ONE"));
    posefield::Rig rig(db);
    posefield::States solver(rig);
    std::vector<double> hand = solver.effector_positions();
    solver.step({hand[0] + 5, hand[1] + 5, hand[2]});
    std::vector<double> before = solver.rotations();
    using posefield::Status;
    expect_error([&] { solver.step(std::vector<double>(6)); }, Status::WrongLength, "targets: 6 given, 3");
    expect_error([&] { solver.step({NAN, 0, 0}); }, Status::InvalidArgument, "target must be finite");
    expect_error([&] { solver.step(hand, {}, 1.0, {}, posefield::RootMode::Given, {0, 0, 0, NAN, 0, 0, 1}); },
                 Status::InvalidArgument, "root rotation must be a finite");
    expect_error([&] { solver.step(hand, {}, 1.0, {1, 2}, posefield::RootMode::Keep, {}); }, Status::WrongLength,
                 "look_at: 2 given");
    // A NaN or infinite orientation weight is refused, with or without an orientation.
    for (double weight : {double(NAN), double(INFINITY)}) {
        for (const std::vector<double>& orientations : {std::vector<double>{}, std::vector<double>{0, 0, 0, 1}}) {
            expect_error([&] { solver.step(hand, orientations, weight, {}, posefield::RootMode::Keep, {}); },
                         Status::InvalidArgument, "orientation_weight must be finite and non-negative");
        }
    }
    std::vector<double> small(4);
    expect_error([&] { solver.rotations(0, small.data(), small.size()); }, Status::WrongLength, "out: 4 given");
    expect_error([&] { solver.rotations(1); }, Status::InvalidArgument, "state 1 out of range");
    expect_error([&] { posefield::States(rig, 1, "fastest"); }, Status::InvalidArgument, "methods are: apf");
    expect_error([&] { posefield::States(rig, 1, "apf", R"({"full_body": true})"); }, Status::InvalidArgument,
                 "full_body cannot change per character");
    expect_error([&] { posefield::Rig(db, nullptr, R"({"max_iterations": 3})"); }, Status::InvalidArgument,
                 "setting max_iterations is each character's own");
    std::vector<double> after = solver.rotations();
    EXPECT_EQ(0, std::memcmp(before.data(), after.data(), before.size() * sizeof(double)));
}

TEST(BadInput, ATruncatedDatabaseIsAnError) {
    std::ifstream file(env("POSEFIELD_TEST_DB_ONE"), std::ios::binary);
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    bytes.resize(bytes.size() / 2);
    expect_error([&] { posefield::Database::from_bytes(bytes); }, posefield::Status::Database, "truncated or corrupted");
    expect_error([&] { posefield::Database::load("/nonexistent/poses.pfdb"); }, posefield::Status::Io, "/nonexistent");
}

TEST(BadInput, ACharacterWithoutHandsCannotMakeARig) {
    posefield::Database db = posefield::Database::load(env("POSEFIELD_TEST_DB_ONE"));
    std::vector<std::string> names = {"Hips", "Spine", "Chest", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot",
                                      "RightUpLeg", "RightLeg", "RightFoot"};
    std::vector<int32_t> parents = {-1, 0, 1, 2, 3, 0, 5, 6, 0, 8, 9};
    std::vector<double> offsets = {0, 100, 0, 0, 10, 0, 0, 15, 0, 0, 20, 0, 0, 10, 0, 10, -5, 0,
                                   0, -45, 0, 0, -40, 0, -10, -5, 0, 0, -45, 0, 0, -40, 0};
    posefield::Character handless = posefield::Character::from_joints(names, parents, offsets, "cm", "y");
    EXPECT_EQ(handless.joint_count(), 11u);
    EXPECT_EQ(handless.joint_name(4), "Head");
    EXPECT_EQ(handless.role_joint("right_hand"), -1);
    expect_error([&] { posefield::Rig(db, &handless); }, posefield::Status::Rig, "right_hand");
    expect_error([&] { posefield::Character::from_joints(names, parents, {1, 2, 3}, "cm", "y"); },
                 posefield::Status::WrongLength, "offsets: 3 given");
}

TEST(UseAfter, MoveAndResetAreErrorsNotCrashes) {
    posefield::Database db = posefield::Database::load(env("POSEFIELD_TEST_DB_ONE"));
    posefield::Rig rig(db);
    posefield::States solver(rig);
    posefield::States moved = std::move(solver);
    EXPECT_GT(moved.joint_count(), 0u);
    expect_error([&] { solver.step({0, 100, 0}); }, posefield::Status::NullPointer,
                 "posefield::States used after it was moved from or reset");
    moved.reset();
    expect_error([&] { moved.rotations(); }, posefield::Status::NullPointer, "used after it was moved from or reset");
    posefield::Database other = std::move(db);
    expect_error([&] { posefield::Rig r(db); }, posefield::Status::NullPointer, "posefield::Database used after");
    posefield::States crowd(rig, 3, "apf", "", 1);
    rig.reset();  // the states keep what they need
    EXPECT_EQ(crowd.count(), 3u);
    crowd.step(std::vector<double>(9, 10.0));
    EXPECT_EQ(crowd.rotations(posefield::all_states).size(), 3 * 4 * crowd.joint_count());
    EXPECT_EQ(crowd.reports().size(), 3u);
    expect_error([&] { posefield::States s(rig); }, posefield::Status::NullPointer, "posefield::Rig used after");
    crowd.reset();
    expect_error([&] { crowd.step(std::vector<double>(9)); }, posefield::Status::NullPointer,
                 "posefield::States used after");
}

TEST(Threads, StatesOnOneRigStepAtOnceAsAlone) {
    posefield::Database db = posefield::Database::load(env("POSEFIELD_TEST_DB_ONE"));
    const posefield::Rig rig(db);
    const int threads = 4, frames = 30;
    auto run = [&](int k) {
        posefield::States solver(rig);
        std::vector<double> hand = solver.effector_positions(), all;
        for (int f = 0; f < frames; f++) {
            solver.step({hand[0] + 0.3 * f, hand[1] + 0.2 * f * (k + 1), hand[2] + k});
            std::vector<double> r = solver.rotations();
            all.insert(all.end(), r.begin(), r.end());
        }
        return all;
    };
    std::vector<std::vector<double>> alone, together(threads);
    for (int k = 0; k < threads; k++) alone.push_back(run(k));
    std::vector<std::thread> workers;
    for (int k = 0; k < threads; k++) workers.emplace_back([&, k] { together[k] = run(k); });
    for (std::thread& w : workers) w.join();
    for (int k = 0; k < threads; k++) EXPECT_EQ(alone[k], together[k]) << "thread " << k;
}

TEST(Handles, EverythingMadeIsFreed) {
    {
        posefield::Database db = posefield::Database::load(env("POSEFIELD_TEST_DB_ONE"));
        posefield::Character c = posefield::Character::of_database(db);
        posefield::Rig rig(db, &c);
        posefield::States s(rig);
        EXPECT_GE(posefield::live_handles(), 4u);
    }
    EXPECT_EQ(posefield::live_handles(), 0u);
}
