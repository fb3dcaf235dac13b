// The C ABI's functions as P/Invoke declarations (include/posefield.h says what each does).
// "posefield_ffi" resolves to libposefield_ffi.so (Linux, Android), posefield_ffi.dll (Windows)
// and libposefield_ffi.dylib (macOS): the native plugin Unity loads from Assets/Plugins.
// Handles are SafeHandles: the marshaller keeps each alive for the call's length and refuses a
// disposed one (ObjectDisposedException), so a handle is never freed while a call uses it.
using System;
using System.Runtime.InteropServices;

namespace Posefield
{
    internal static class Native
    {
        internal const string Library = "posefield_ffi";

        internal delegate Status TextCall(byte[] buf, UIntPtr len, out UIntPtr needed);

        [DllImport(Library)] internal static extern Status posefield_abi_version(out uint version);
        [DllImport(Library)] internal static extern Status posefield_live_handles(out UIntPtr count);
        [DllImport(Library)] internal static extern Status posefield_last_error_message(byte[] buf, UIntPtr len, out UIntPtr needed);

        [DllImport(Library)] internal static extern Status posefield_database_load(byte[] path, out DatabaseHandle db);
        [DllImport(Library)] internal static extern Status posefield_database_from_bytes(byte[] bytes, UIntPtr len, out DatabaseHandle db);
        [DllImport(Library)] internal static extern Status posefield_database_free(IntPtr db);
        [DllImport(Library)] internal static extern Status posefield_database_pose_count(DatabaseHandle db, out UIntPtr count);
        [DllImport(Library)] internal static extern Status posefield_database_effector_count(DatabaseHandle db, out UIntPtr count);

        [DllImport(Library)] internal static extern Status posefield_character_load(byte[] path, byte[] mappingJson, out CharacterHandle character);
        [DllImport(Library)] internal static extern Status posefield_character_from_joints(IntPtr[] names, int[] parents, UIntPtr jointCount, double[] offsets, UIntPtr offsetsLen, byte[] units, byte[] up, byte[] mappingJson, out CharacterHandle character);
        [DllImport(Library)] internal static extern Status posefield_character_of_database(DatabaseHandle db, out CharacterHandle character);
        [DllImport(Library)] internal static extern Status posefield_character_free(IntPtr character);
        [DllImport(Library)] internal static extern Status posefield_character_joint_count(CharacterHandle character, out UIntPtr count);
        [DllImport(Library)] internal static extern Status posefield_character_joint_name(CharacterHandle character, UIntPtr index, byte[] buf, UIntPtr len, out UIntPtr needed);
        [DllImport(Library)] internal static extern Status posefield_character_joint_parent(CharacterHandle character, UIntPtr index, out int parent);
        [DllImport(Library)] internal static extern Status posefield_character_role_joint(CharacterHandle character, byte[] role, out int joint);
        [DllImport(Library)] internal static extern Status posefield_character_cm_per_unit(CharacterHandle character, out double cmPerUnit);
        [DllImport(Library)] internal static extern Status posefield_character_up_axis(CharacterHandle character, out uint axis);

        [DllImport(Library)] internal static extern Status posefield_solver_new(DatabaseHandle db, CharacterHandle character, byte[] method, byte[] settingsJson, out SolverHandle solver);
        [DllImport(Library)] internal static extern Status posefield_solver_new(DatabaseHandle db, IntPtr noCharacter, byte[] method, byte[] settingsJson, out SolverHandle solver);
        [DllImport(Library)] internal static extern Status posefield_solver_free(IntPtr solver);
        [DllImport(Library)] internal static extern Status posefield_solver_step(SolverHandle solver, double[] targets, UIntPtr targetsLen, out StepReport report);
        [DllImport(Library)] internal static extern Status posefield_solver_step_aimed(SolverHandle solver, double[] targets, UIntPtr targetsLen, double[] orientations, UIntPtr orientationsLen, double orientationWeight, double[] lookAt, UIntPtr lookAtLen, RootMode rootMode, double[] root, UIntPtr rootLen, out StepReport report);
        [DllImport(Library)] internal static extern Status posefield_solver_reset(SolverHandle solver, double[] root, UIntPtr rootLen);
        [DllImport(Library)] internal static extern Status posefield_solver_joint_count(SolverHandle solver, out UIntPtr count);
        [DllImport(Library)] internal static extern Status posefield_solver_effector_count(SolverHandle solver, out UIntPtr count);
        [DllImport(Library)] internal static extern Status posefield_solver_effector_name(SolverHandle solver, UIntPtr index, byte[] buf, UIntPtr len, out UIntPtr needed);
        [DllImport(Library)] internal static extern Status posefield_solver_settings_json(SolverHandle solver, byte[] buf, UIntPtr len, out UIntPtr needed);
        [DllImport(Library)] internal static extern Status posefield_solver_rotations(SolverHandle solver, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_solver_translations(SolverHandle solver, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_solver_transforms(SolverHandle solver, Space space, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_solver_residuals(SolverHandle solver, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_solver_effector_positions(SolverHandle solver, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_solver_root(SolverHandle solver, double[] output, UIntPtr len);

        [DllImport(Library)] internal static extern Status posefield_batch_new(DatabaseHandle db, IntPtr noCharacter, byte[] method, byte[] settingsJson, UIntPtr count, UIntPtr threads, out BatchHandle batch);
        [DllImport(Library)] internal static extern Status posefield_batch_new(DatabaseHandle db, CharacterHandle character, byte[] method, byte[] settingsJson, UIntPtr count, UIntPtr threads, out BatchHandle batch);
        [DllImport(Library)] internal static extern Status posefield_batch_free(IntPtr batch);
        [DllImport(Library)] internal static extern Status posefield_batch_sizes(BatchHandle batch, out UIntPtr characters, out UIntPtr joints, out UIntPtr effectors);
        [DllImport(Library)] internal static extern Status posefield_batch_step(BatchHandle batch, double[] targets, UIntPtr targetsLen, double[] roots, UIntPtr rootsLen);
        [DllImport(Library)] internal static extern Status posefield_batch_rotations(BatchHandle batch, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_batch_transforms(BatchHandle batch, Space space, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_batch_residuals(BatchHandle batch, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_batch_reports(BatchHandle batch, [Out] StepReport[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_batch_reset(BatchHandle batch, UIntPtr index);
    }
}
