// A pose database and a character: read only once made, so any thread may use them at once.
using System;
using System.Runtime.InteropServices;

namespace Posefield
{
    /// <summary>A pose database, from a file or from bytes (a game ships it as an asset).</summary>
    /// <example><code>
    /// using (var db = Database.Load("poses.pfdb"))
    /// using (var rig = new Rig(db))
    /// using (var one = new States(rig))
    ///     one.Step(new[] { 20.0, 120.0, 30.0 });
    /// </code></example>
    public sealed class Database : IDisposable
    {
        internal readonly DatabaseHandle Handle;

        private Database(DatabaseHandle handle) { Handle = handle; }

        /// <summary>Reads a database file (its version, checksum and shapes checked).</summary>
        public static Database Load(string path)
        {
            if (path == null) throw new ArgumentNullException(nameof(path));
            DatabaseHandle handle;
            Library.Check(Native.posefield_database_load(Library.Utf8(path), out handle));
            return new Database(handle);
        }

        /// <summary>Reads a database from a file's contents held in memory (a TextAsset's bytes).</summary>
        public static Database FromBytes(byte[] bytes)
        {
            if (bytes == null) throw new ArgumentNullException(nameof(bytes));
            DatabaseHandle handle;
            Library.Check(Native.posefield_database_from_bytes(bytes, Library.Length(bytes), out handle));
            return new Database(handle);
        }

        /// <summary>The number of stored poses.</summary>
        public int PoseCount
        {
            get { Library.Live(Handle, nameof(Database)); UIntPtr n; Library.Check(Native.posefield_database_pose_count(Handle, out n)); return (int)n; }
        }

        /// <summary>The number of effectors the database was built for.</summary>
        public int EffectorCount
        {
            get { Library.Live(Handle, nameof(Database)); UIntPtr n; Library.Check(Native.posefield_database_effector_count(Handle, out n)); return (int)n; }
        }

        public void Dispose() => Handle.Dispose();
    }

    /// <summary>The character a solver animates: a rig file's, the database's own, or an engine's joint table.</summary>
    public sealed class Character : IDisposable
    {
        internal readonly CharacterHandle Handle;

        private Character(CharacterHandle handle) { Handle = handle; }

        /// <summary>The character of a BVH or glTF file; roles detected, or as mappingJson (the CLI's --mapping JSON) says.</summary>
        public static Character Load(string path, string mappingJson = null)
        {
            if (path == null) throw new ArgumentNullException(nameof(path));
            CharacterHandle handle;
            Library.Check(Native.posefield_character_load(Library.Utf8(path), Library.Utf8(mappingJson), out handle));
            return new Character(handle);
        }

        /// <summary>The database's own character.</summary>
        public static Character OfDatabase(Database db)
        {
            if (db == null) throw new ArgumentNullException(nameof(db));
            CharacterHandle handle;
            Library.Check(Native.posefield_character_of_database(db.Handle, out handle));
            return new Character(handle);
        }

        /// <summary>A character from an engine's joint table: names, parents (-1 for none, parents
        /// first) and rest offsets (3 per joint, in world axes: see the header), in `units` ("m",
        /// "cm") with `up` ("y", "z").</summary>
        public static Character FromJoints(string[] names, int[] parents, double[] offsets, string units, string up, string mappingJson = null)
        {
            if (names == null) throw new ArgumentNullException(nameof(names));
            var pointers = new IntPtr[names.Length];
            try
            {
                for (int j = 0; j < names.Length; j++)
                {
                    byte[] utf8 = Library.Utf8(names[j]);
                    if (utf8 == null) continue;
                    pointers[j] = Marshal.AllocHGlobal(utf8.Length);
                    Marshal.Copy(utf8, 0, pointers[j], utf8.Length);
                }
                if (parents != null && parents.Length != names.Length)
                    throw new PosefieldException(Status.WrongLength, $"parents: {parents.Length} given, one per name ({names.Length}) expected");
                CharacterHandle handle;
                Library.Check(Native.posefield_character_from_joints(pointers, parents, Library.Length(names), offsets, Library.Length(offsets),
                    Library.Utf8(units), Library.Utf8(up), Library.Utf8(mappingJson), out handle));
                return new Character(handle);
            }
            finally
            {
                foreach (IntPtr p in pointers) if (p != IntPtr.Zero) Marshal.FreeHGlobal(p);
            }
        }

        /// <summary>Joints of the whole rig: every pose result holds this many, in this order.</summary>
        public int JointCount
        {
            get { Library.Live(Handle, nameof(Character)); UIntPtr n; Library.Check(Native.posefield_character_joint_count(Handle, out n)); return (int)n; }
        }

        public string JointName(int joint)
        {
            Library.Live(Handle, nameof(Character));
            var index = (UIntPtr)checked((uint)joint);
            return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_character_joint_name(Handle, index, buf, len, out needed));
        }

        /// <summary>A joint's parent (-1 for a top joint).</summary>
        public int JointParent(int joint)
        {
            Library.Live(Handle, nameof(Character));
            int parent;
            Library.Check(Native.posefield_character_joint_parent(Handle, (UIntPtr)checked((uint)joint), out parent));
            return parent;
        }

        /// <summary>The joint with a role ("right_hand", "head", ...), -1 where the rig has none.</summary>
        public int RoleJoint(string role)
        {
            Library.Live(Handle, nameof(Character));
            int joint;
            Library.Check(Native.posefield_character_role_joint(Handle, Library.Utf8(role), out joint));
            return joint;
        }

        /// <summary>Centimetres per rig unit: targets and results are in rig units.</summary>
        public double CmPerUnit
        {
            get { Library.Live(Handle, nameof(Character)); double v; Library.Check(Native.posefield_character_cm_per_unit(Handle, out v)); return v; }
        }

        public UpAxis Up
        {
            get { Library.Live(Handle, nameof(Character)); uint v; Library.Check(Native.posefield_character_up_axis(Handle, out v)); return (UpAxis)v; }
        }

        public void Dispose() => Handle.Dispose();
    }
}
