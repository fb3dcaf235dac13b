// posefield.hpp: a header-only C++17 wrapper of posefield's C ABI (posefield.h), for Unreal,
// Godot and any C++ engine.
//
// - RAII: Database, Character, Solver and Batch own their native object, free it in their
//   destructor (or in reset()), and move but never copy.
// - Errors are exceptions: a call whose status is not POSEFIELD_STATUS_OK throws posefield::Error,
//   carrying the status and the library's one-line message. Exceptions because a failed call is
//   rare (a bad asset, a programming error), and a frame's code then reads as what it does; a
//   build without exceptions (Unreal's default: set bEnableExceptions = true in the module's
//   Build.cs to use this header) calls the C functions of posefield.h directly instead.
// - A moved-from or reset object throws posefield::Error (status NullPointer) on use, with a
//   message saying so, instead of passing a null handle on.
//
// Example:
//   posefield::Database db = posefield::Database::load("poses.pfdb");
//   posefield::Character cc = posefield::Character::load("character.bvh");
//   posefield::Solver solver(db, &cc, "apf", R"({"effectors": ["right_hand", "left_hand", "head"],
//                                              "full_body": true, "free_root": true})");
//   posefield::StepReport report = solver.step(targets);       // 3 doubles per effector, world
//   std::vector<double> bones = solver.transforms(posefield::Space::World);  // 7 per joint
#ifndef POSEFIELD_HPP
#define POSEFIELD_HPP

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "posefield.h"

namespace posefield {

enum class Status : int32_t {
    Ok = POSEFIELD_STATUS_OK,
    NullPointer = POSEFIELD_STATUS_NULL_POINTER,
    InvalidHandle = POSEFIELD_STATUS_INVALID_HANDLE,
    WrongLength = POSEFIELD_STATUS_WRONG_LENGTH,
    InvalidArgument = POSEFIELD_STATUS_INVALID_ARGUMENT,
    Io = POSEFIELD_STATUS_IO,
    Bvh = POSEFIELD_STATUS_BVH,
    Gltf = POSEFIELD_STATUS_GLTF,
    Rig = POSEFIELD_STATUS_RIG,
    Database = POSEFIELD_STATUS_DATABASE,
    Mismatch = POSEFIELD_STATUS_MISMATCH,
    Busy = POSEFIELD_STATUS_BUSY,
    Panic = POSEFIELD_STATUS_PANIC,
};

enum class Space : uint32_t { World = POSEFIELD_SPACE_WORLD, Model = POSEFIELD_SPACE_MODEL, Local = POSEFIELD_SPACE_LOCAL };
enum class RootMode : uint32_t { Keep = POSEFIELD_ROOT_KEEP, Given = POSEFIELD_ROOT_GIVEN, Ground = POSEFIELD_ROOT_GROUND };
enum class UpAxis : uint32_t { Y = POSEFIELD_UP_AXIS_Y, Z = POSEFIELD_UP_AXIS_Z };
using StepReport = PosefieldStepReport;

/// A call that did not succeed: its status and the library's message.
class Error : public std::runtime_error {
public:
    Error(Status status, const std::string& message)
        : std::runtime_error(std::string(posefield_status_name(static_cast<int32_t>(status))) + ": " + message),
          status_(status) {}
    Status status() const noexcept { return status_; }

private:
    Status status_;
};

namespace detail {

/// The calling thread's last error message.
inline std::string last_error() {
    size_t needed = 0;
    if (posefield_last_error_message(nullptr, 0, &needed) != POSEFIELD_STATUS_OK || needed == 0) return "";
    std::string text(needed, '\0');
    posefield_last_error_message(&text[0], needed, nullptr);
    text.resize(needed - 1);
    return text;
}

inline void check(PosefieldStatus status) {
    if (status != POSEFIELD_STATUS_OK) throw Error(static_cast<Status>(status), last_error());
}

inline const char* or_null(const std::string& text) { return text.empty() ? nullptr : text.c_str(); }

/// Text a call writes into a buffer: its size asked first.
template <class Call>
std::string text(Call call) {
    size_t needed = 0;
    check(call(nullptr, 0, &needed));
    std::string out(needed, '\0');
    check(call(&out[0], needed, &needed));
    out.resize(needed - 1);
    return out;
}

/// Owns one native object of type T, freed by Free; move-only.
template <class T, PosefieldStatus (*Free)(T*)>
class Owned {
public:
    Owned() = default;
    Owned(T* ptr, const char* what) : ptr_(ptr), what_(what) {}
    Owned(Owned&& other) noexcept : ptr_(std::exchange(other.ptr_, nullptr)), what_(other.what_) {}
    Owned& operator=(Owned&& other) noexcept {
        if (this != &other) {
            reset();
            ptr_ = std::exchange(other.ptr_, nullptr);
            what_ = other.what_;
        }
        return *this;
    }
    Owned(const Owned&) = delete;
    Owned& operator=(const Owned&) = delete;
    ~Owned() { reset(); }

    /// The handle; a moved-from or reset object throws instead of passing null on.
    T* get() const {
        if (ptr_ == nullptr)
            throw Error(Status::NullPointer, std::string(what_) + " used after it was moved from or reset");
        return ptr_;
    }
    void reset() noexcept {
        if (ptr_ != nullptr) Free(std::exchange(ptr_, nullptr));
    }
    explicit operator bool() const noexcept { return ptr_ != nullptr; }

private:
    T* ptr_ = nullptr;
    const char* what_ = "posefield object";
};

}  // namespace detail

/// A pose database, from a file or from bytes in memory. Read only: share it between threads.
class Database {
public:
    static Database load(const std::string& path) {
        PosefieldDatabase* db = nullptr;
        detail::check(posefield_database_load(path.c_str(), &db));
        return Database(db);
    }
    static Database from_bytes(const uint8_t* bytes, size_t len) {
        PosefieldDatabase* db = nullptr;
        detail::check(posefield_database_from_bytes(bytes, len, &db));
        return Database(db);
    }
    static Database from_bytes(const std::vector<uint8_t>& bytes) { return from_bytes(bytes.data(), bytes.size()); }

    size_t pose_count() const { size_t n = 0; detail::check(posefield_database_pose_count(get(), &n)); return n; }
    size_t effector_count() const { size_t n = 0; detail::check(posefield_database_effector_count(get(), &n)); return n; }
    PosefieldDatabase* get() const { return owned_.get(); }
    void reset() noexcept { owned_.reset(); }

private:
    explicit Database(PosefieldDatabase* db) : owned_(db, "posefield::Database") {}
    detail::Owned<PosefieldDatabase, posefield_database_free> owned_;
};

/// The character a solver animates. Read only: share it between threads.
class Character {
public:
    /// A BVH or glTF file's character; `mapping_json` as the CLI's --mapping file ("" to detect).
    static Character load(const std::string& path, const std::string& mapping_json = "") {
        PosefieldCharacter* c = nullptr;
        detail::check(posefield_character_load(path.c_str(), detail::or_null(mapping_json), &c));
        return Character(c);
    }
    static Character of_database(const Database& db) {
        PosefieldCharacter* c = nullptr;
        detail::check(posefield_character_of_database(db.get(), &c));
        return Character(c);
    }
    /// An engine's joint table: names, parents (-1 for none) and rest offsets (3 per joint, world
    /// axes: see posefield.h), in `units` ("m", "cm") with `up` ("y", "z").
    static Character from_joints(const std::vector<std::string>& names, const std::vector<int32_t>& parents,
                                 const std::vector<double>& offsets, const std::string& units, const std::string& up,
                                 const std::string& mapping_json = "") {
        if (parents.size() != names.size())
            throw Error(Status::WrongLength, "parents: " + std::to_string(parents.size()) + " given, one per name (" +
                                                 std::to_string(names.size()) + ") expected");
        std::vector<const char*> pointers;
        for (const std::string& n : names) pointers.push_back(n.c_str());
        PosefieldCharacter* c = nullptr;
        detail::check(posefield_character_from_joints(pointers.data(), parents.data(), names.size(), offsets.data(),
                                                      offsets.size(), detail::or_null(units), detail::or_null(up),
                                                      detail::or_null(mapping_json), &c));
        return Character(c);
    }

    size_t joint_count() const { size_t n = 0; detail::check(posefield_character_joint_count(get(), &n)); return n; }
    std::string joint_name(size_t joint) const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_character_joint_name(get(), joint, buf, len, needed);
        });
    }
    int32_t joint_parent(size_t joint) const { int32_t p = 0; detail::check(posefield_character_joint_parent(get(), joint, &p)); return p; }
    /// The joint with `role` ("right_hand", "head", ...), -1 where the rig has none.
    int32_t role_joint(const std::string& role) const { int32_t j = 0; detail::check(posefield_character_role_joint(get(), role.c_str(), &j)); return j; }
    double cm_per_unit() const { double v = 0; detail::check(posefield_character_cm_per_unit(get(), &v)); return v; }
    UpAxis up_axis() const { uint32_t a = 0; detail::check(posefield_character_up_axis(get(), &a)); return static_cast<UpAxis>(a); }
    PosefieldCharacter* get() const { return owned_.get(); }
    void reset() noexcept { owned_.reset(); }

private:
    explicit Character(PosefieldCharacter* c) : owned_(c, "posefield::Character") {}
    detail::Owned<PosefieldCharacter, posefield_character_free> owned_;
};

/// One character's solver: a step moves its pose toward the targets. One thread at a time
/// (another thread's call meanwhile throws Error with Status::Busy); many solvers on one
/// Database step on as many threads at once.
class Solver {
public:
    /// A solver on `db` animating `character` (null: the database's own); `method` "apf", "dls" or
    /// "nearest"; `settings_json` the settings by name ("" for the defaults).
    explicit Solver(const Database& db, const Character* character = nullptr, const std::string& method = "apf",
                    const std::string& settings_json = "") {
        PosefieldSolver* s = nullptr;
        detail::check(posefield_solver_new(db.get(), character ? character->get() : nullptr, detail::or_null(method),
                                           detail::or_null(settings_json), &s));
        owned_ = Owned(s, "posefield::Solver");
    }

    size_t joint_count() const { size_t n = 0; detail::check(posefield_solver_joint_count(get(), &n)); return n; }
    size_t effector_count() const { size_t n = 0; detail::check(posefield_solver_effector_count(get(), &n)); return n; }
    std::string effector_name(size_t k) const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_solver_effector_name(get(), k, buf, len, needed);
        });
    }
    std::string settings_json() const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_solver_settings_json(get(), buf, len, needed);
        });
    }

    /// One step toward `targets` (3 per effector, world, rig units), the root kept.
    StepReport step(const double* targets, size_t len) {
        StepReport r{};
        detail::check(posefield_solver_step(get(), targets, len, &r));
        return r;
    }
    StepReport step(const std::vector<double>& targets) { return step(targets.data(), targets.size()); }

    /// A step with aims: orientations (4 per effector, x, y, z, w; 4 zeros for none; empty for
    /// none), a look-at point (3 numbers or empty), and the root given, its ground, or kept.
    StepReport step(const std::vector<double>& targets, const std::vector<double>& orientations,
                    double orientation_weight, const std::vector<double>& look_at, RootMode root_mode,
                    const std::vector<double>& root) {
        StepReport r{};
        detail::check(posefield_solver_step_aimed(get(), targets.data(), targets.size(), orientations.data(),
                                                  orientations.size(), orientation_weight, look_at.data(),
                                                  look_at.size(), static_cast<uint32_t>(root_mode), root.data(),
                                                  root.size(), &r));
        return r;
    }

    /// Back to the neutral pose at `root` (7 numbers), or at the default root (empty).
    void reset_pose(const std::vector<double>& root = {}) { detail::check(posefield_solver_reset(get(), root.data(), root.size())); }

    void rotations(double* out, size_t len) const { detail::check(posefield_solver_rotations(get(), out, len)); }
    /// Local rotations, 4 per joint (x, y, z, w).
    std::vector<double> rotations() const { return filled(4 * joint_count(), posefield_solver_rotations); }
    std::vector<double> translations() const { return filled(3 * joint_count(), posefield_solver_translations); }
    void transforms(Space space, double* out, size_t len) const {
        detail::check(posefield_solver_transforms(get(), static_cast<uint32_t>(space), out, len));
    }
    /// Every joint's transform in `space`, 7 per joint (x, y, z, qx, qy, qz, qw).
    std::vector<double> transforms(Space space) const {
        std::vector<double> out(7 * joint_count());
        transforms(space, out.data(), out.size());
        return out;
    }
    std::vector<double> residuals() const { return filled(effector_count(), posefield_solver_residuals); }
    std::vector<double> effector_positions() const { return filled(3 * effector_count(), posefield_solver_effector_positions); }
    std::vector<double> root() const { return filled(7, posefield_solver_root); }

    PosefieldSolver* get() const { return owned_.get(); }
    /// Frees the solver now; using it afterwards throws.
    void reset() noexcept { owned_.reset(); }

private:
    using Owned = detail::Owned<PosefieldSolver, posefield_solver_free>;
    std::vector<double> filled(size_t n, PosefieldStatus (*f)(const PosefieldSolver*, double*, size_t)) const {
        std::vector<double> out(n);
        detail::check(f(get(), out.data(), out.size()));
        return out;
    }
    Owned owned_;
};

/// Many characters on one database stepped together on threads of the batch's own; each steps
/// exactly as a lone Solver would.
class Batch {
public:
    Batch(const Database& db, size_t count, const Character* character = nullptr, const std::string& method = "apf",
          const std::string& settings_json = "", size_t threads = 0) {
        PosefieldBatch* b = nullptr;
        detail::check(posefield_batch_new(db.get(), character ? character->get() : nullptr, detail::or_null(method),
                                          detail::or_null(settings_json), count, threads, &b));
        owned_ = Owned(b, "posefield::Batch");
    }

    size_t count() const { return sizes()[0]; }
    size_t joint_count() const { return sizes()[1]; }
    size_t effector_count() const { return sizes()[2]; }
    /// Every character's step: targets 3 per effector per character; roots 7 per character, or
    /// empty to keep them.
    void step(const std::vector<double>& targets, const std::vector<double>& roots = {}) {
        detail::check(posefield_batch_step(get(), targets.data(), targets.size(), roots.data(), roots.size()));
    }
    std::vector<double> rotations() const {
        std::vector<double> out(4 * joint_count() * count());
        detail::check(posefield_batch_rotations(get(), out.data(), out.size()));
        return out;
    }
    std::vector<StepReport> reports() const {
        std::vector<StepReport> out(count());
        detail::check(posefield_batch_reports(get(), out.data(), out.size()));
        return out;
    }
    PosefieldBatch* get() const { return owned_.get(); }
    void reset() noexcept { owned_.reset(); }

private:
    using Owned = detail::Owned<PosefieldBatch, posefield_batch_free>;
    std::vector<size_t> sizes() const {
        std::vector<size_t> s(3);
        detail::check(posefield_batch_sizes(get(), &s[0], &s[1], &s[2]));
        return s;
    }
    Owned owned_;
};

/// How many native objects are live (0 once everything made is destroyed).
inline size_t live_handles() { size_t n = 0; detail::check(posefield_live_handles(&n)); return n; }

}  // namespace posefield

#endif
