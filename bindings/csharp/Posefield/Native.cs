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

        [DllImport(Library)] internal static extern Status posefield_rig_new(DatabaseHandle db, CharacterHandle character, byte[] settingsJson, out RigHandle rig);
        [DllImport(Library)] internal static extern Status posefield_rig_new(DatabaseHandle db, IntPtr noCharacter, byte[] settingsJson, out RigHandle rig);
        [DllImport(Library)] internal static extern Status posefield_rig_free(IntPtr rig);
        [DllImport(Library)] internal static extern Status posefield_rig_sizes(RigHandle rig, out UIntPtr joints, out UIntPtr effectors);
        [DllImport(Library)] internal static extern Status posefield_rig_effector_name(RigHandle rig, UIntPtr index, byte[] buf, UIntPtr len, out UIntPtr needed);
        [DllImport(Library)] internal static extern Status posefield_rig_settings_json(RigHandle rig, byte[] buf, UIntPtr len, out UIntPtr needed);

        [DllImport(Library)] internal static extern Status posefield_states_new(RigHandle rig, byte[] method, byte[] settingsJson, UIntPtr count, UIntPtr threads, out StatesHandle states);
        [DllImport(Library)] internal static extern Status posefield_states_free(IntPtr states);
        [DllImport(Library)] internal static extern Status posefield_states_sizes(StatesHandle states, out UIntPtr count, out UIntPtr joints, out UIntPtr effectors);
        [DllImport(Library)] internal static extern Status posefield_states_reset(StatesHandle states, UIntPtr index, double[] root, UIntPtr rootLen);
        [DllImport(Library)] internal static extern Status posefield_states_set_settings(StatesHandle states, UIntPtr index, byte[] settingsJson);
        [DllImport(Library)] internal static extern Status posefield_states_settings_json(StatesHandle states, UIntPtr index, byte[] buf, UIntPtr len, out UIntPtr needed);
        [DllImport(Library)] internal static extern Status posefield_states_step(StatesHandle states, double[] targets, UIntPtr targetsLen, double[] orientations, UIntPtr orientationsLen, double orientationWeight, double[] lookAt, UIntPtr lookAtLen, RootMode rootMode, double[] roots, UIntPtr rootsLen);
        [DllImport(Library)] internal static extern Status posefield_states_rotations(StatesHandle states, UIntPtr index, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_translations(StatesHandle states, UIntPtr index, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_transforms(StatesHandle states, UIntPtr index, Space space, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_residuals(StatesHandle states, UIntPtr index, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_effector_positions(StatesHandle states, UIntPtr index, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_roots(StatesHandle states, UIntPtr index, double[] output, UIntPtr len);
        [DllImport(Library)] internal static extern Status posefield_states_reports(StatesHandle states, UIntPtr index, [Out] StepReport[] output, UIntPtr len);
    }
}
