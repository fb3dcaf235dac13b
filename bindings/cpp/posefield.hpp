// posefield.hpp: a header-only C++17 wrapper of posefield's C ABI (posefield.h), for Unreal,
// Godot and any C++ engine.
//
// - RAII: Database, Character, Rig and States own their native object, free it in their
//   destructor (or in reset()), and move but never copy.
// - One family: a Rig is a database retargeted onto a character once (read only, shared by any
//   number of threads); States are one or many characters made on it and stepped in one call (one
//   state is a solver, many a crowd).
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
//   posefield::Rig rig(db, &cc, R"({"effectors": ["right_hand", "left_hand", "head"], "full_body": true})");
//   posefield::States one(rig, 1, "apf", R"({"free_root": true})");   // or 1,000 for a crowd
//   one.step(targets);                                        // 3 doubles per effector, world
//   posefield::StepReport report = one.report();
//   std::vector<double> bones = one.transforms(posefield::Space::World);  // 7 per joint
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
class Database : public detail::Owned<PosefieldDatabase, posefield_database_free> {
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

private:
    explicit Database(PosefieldDatabase* db) : Owned(db, "posefield::Database") {}
};

/// The character a rig animates. Read only: share it between threads.
class Character : public detail::Owned<PosefieldCharacter, posefield_character_free> {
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

private:
    explicit Character(PosefieldCharacter* c) : Owned(c, "posefield::Character") {}
};

/// A database retargeted onto a character once, under the settings every character of it
/// shares (effectors, full body, ...). Read only: share it between threads; States made on it
/// keep what they need, so it may be destroyed before them.
/// (`reset()` frees the rig now; using it afterwards throws, the States made on it keep working.)
class Rig : public detail::Owned<PosefieldRig, posefield_rig_free> {
public:
    /// The rig of `db` on `character` (null: the database's own); `settings_json` the rig's
    /// settings by name ("" for the defaults), e.g. R"({"effectors": ["right_hand", "head"]})".
    explicit Rig(const Database& db, const Character* character = nullptr, const std::string& settings_json = "")
        : Owned(made(db, character, settings_json), "posefield::Rig") {}

    /// Joints of the character's whole rig (every pose result holds this many per state).
    size_t joint_count() const { return sizes()[0]; }
    size_t effector_count() const { return sizes()[1]; }
    std::string effector_name(size_t k) const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_rig_effector_name(get(), k, buf, len, needed);
        });
    }
    std::string settings_json() const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_rig_settings_json(get(), buf, len, needed);
        });
    }

private:
    static PosefieldRig* made(const Database& db, const Character* character, const std::string& settings_json) {
        PosefieldRig* r = nullptr;
        detail::check(posefield_rig_new(db.get(), character ? character->get() : nullptr,
                                        detail::or_null(settings_json), &r));
        return r;
    }
    std::vector<size_t> sizes() const {
        std::vector<size_t> s(2);
        detail::check(posefield_rig_sizes(get(), &s[0], &s[1]));
        return s;
    }
};

/// In place of a state's index: every state of the handle, in turn.
constexpr size_t all_states = POSEFIELD_ALL_STATES;

/// Character states on one Rig, each its own pose, root and settings, stepped together in one
/// call: one state is a solver, many a crowd. Results come out of one state (its index) or of
/// every state in turn (all_states), into the caller's buffer (the overloads taking `out`, which
/// allocate nothing) or into a new vector. One thread at a time (another thread's call meanwhile
/// throws Error with Status::Busy); many States on one Rig step on as many threads at once.
/// (`reset()` frees the states now; using them afterwards throws.)
class States : public detail::Owned<PosefieldStates, posefield_states_free> {
public:
    /// `count` states on `rig`; `method` "apf", "dls" or "nearest"; `settings_json` each
    /// character's own settings by name ("" for the defaults); `threads` the handle's own pool
    /// (0: one thread per core, shared).
    explicit States(const Rig& rig, size_t count = 1, const std::string& method = "apf",
                    const std::string& settings_json = "", size_t threads = 0)
        : Owned(made(rig, count, method, settings_json, threads), "posefield::States") {}

    size_t count() const { return sizes()[0]; }
    size_t joint_count() const { return sizes()[1]; }
    size_t effector_count() const { return sizes()[2]; }
    std::string settings_json(size_t index = 0) const {
        return detail::text([&](char* buf, size_t len, size_t* needed) {
            return posefield_states_settings_json(get(), index, buf, len, needed);
        });
    }
    /// State `index`'s (or every state's) own settings with `settings_json` merged in.
    void set_settings(size_t index, const std::string& settings_json) {
        detail::check(posefield_states_set_settings(get(), index, settings_json.c_str()));
    }

    /// One step of every state toward `targets` (3 per effector per state, world, rig units),
    /// the roots kept.
    void step(const double* targets, size_t len) {
        detail::check(posefield_states_step(get(), targets, len, nullptr, 0, 1.0, nullptr, 0, POSEFIELD_ROOT_KEEP,
                                            nullptr, 0));
    }
    void step(const std::vector<double>& targets) { step(targets.data(), targets.size()); }

    /// A step with aims: orientations (4 per effector per state, x, y, z, w; 4 zeros for none;
    /// empty for none), a look-at point (3 numbers, 3 per state, or empty), and the roots given
    /// (7 per state), their ground, or kept (empty).
    void step(const std::vector<double>& targets, const std::vector<double>& orientations, double orientation_weight,
              const std::vector<double>& look_at, RootMode root_mode, const std::vector<double>& roots) {
        detail::check(posefield_states_step(get(), targets.data(), targets.size(), orientations.data(),
                                            orientations.size(), orientation_weight, look_at.data(), look_at.size(),
                                            static_cast<uint32_t>(root_mode), roots.data(), roots.size()));
    }

    /// State `index` (or every state) back to the neutral pose at `root` (7 numbers), or at
    /// the default root (empty).
    void reset_pose(size_t index = 0, const std::vector<double>& root = {}) {
        detail::check(posefield_states_reset(get(), index, root.data(), root.size()));
    }

    /// What the last step did, of state `index`.
    StepReport report(size_t index = 0) const {
        StepReport r{};
        detail::check(posefield_states_reports(get(), index, &r, 1));
        return r;
    }
    std::vector<StepReport> reports() const {
        std::vector<StepReport> out(count());
        detail::check(posefield_states_reports(get(), all_states, out.data(), out.size()));
        return out;
    }

    /// Local rotations, 4 per joint (x, y, z, w), of state `index` (or of every state).
    void rotations(size_t index, double* out, size_t len) const {
        detail::check(posefield_states_rotations(get(), index, out, len));
    }
    std::vector<double> rotations(size_t index = 0) const { return filled(index, 4, joint_count(), posefield_states_rotations); }
    std::vector<double> translations(size_t index = 0) const {
        return filled(index, 3, joint_count(), posefield_states_translations);
    }
    void transforms(size_t index, Space space, double* out, size_t len) const {
        detail::check(posefield_states_transforms(get(), index, static_cast<uint32_t>(space), out, len));
    }
    /// Every joint's transform in `space`, 7 per joint (x, y, z, qx, qy, qz, qw).
    std::vector<double> transforms(Space space, size_t index = 0) const {
        std::vector<double> out(7 * joint_count() * of(index));
        transforms(index, space, out.data(), out.size());
        return out;
    }
    std::vector<double> residuals(size_t index = 0) const {
        return filled(index, 1, effector_count(), posefield_states_residuals);
    }
    std::vector<double> effector_positions(size_t index = 0) const {
        return filled(index, 3, effector_count(), posefield_states_effector_positions);
    }
    std::vector<double> roots(size_t index = 0) const { return filled(index, 7, 1, posefield_states_roots); }


private:
    static PosefieldStates* made(const Rig& rig, size_t count, const std::string& method,
                                 const std::string& settings_json, size_t threads) {
        PosefieldStates* s = nullptr;
        detail::check(posefield_states_new(rig.get(), detail::or_null(method), detail::or_null(settings_json), count,
                                           threads, &s));
        return s;
    }
    using Reader = PosefieldStatus (*)(const PosefieldStates*, size_t, double*, size_t);
    std::vector<size_t> sizes() const {
        std::vector<size_t> s(3);
        detail::check(posefield_states_sizes(get(), &s[0], &s[1], &s[2]));
        return s;
    }
    /// The states `index` reads: one, or all.
    size_t of(size_t index) const { return index == all_states ? count() : 1; }
    std::vector<double> filled(size_t index, size_t per, size_t n, Reader f) const {
        std::vector<double> out(per * n * of(index));
        detail::check(f(get(), index, out.data(), out.size()));
        return out;
    }
};

/// How many native objects are live (0 once everything made is destroyed).
inline size_t live_handles() { size_t n = 0; detail::check(posefield_live_handles(&n)); return n; }

}  // namespace posefield

#endif
