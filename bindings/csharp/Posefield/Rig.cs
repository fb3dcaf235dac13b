// A rig: a database retargeted onto a character once, under the settings every character of it
// shares (effectors, full body, ...). Read only: any number of threads use it at once, and States
// made on it keep what they need, so it may be disposed before them.
using System;

namespace Posefield
{
    /// <summary>A database retargeted onto a character once; States are made on it.</summary>
    /// <example><code>
    /// using (var db = Database.Load("three.pfdb"))
    /// using (var cc = Character.Load("character.bvh"))
    /// using (var rig = new Rig(db, cc, "{\"effectors\": [\"right_hand\", \"left_hand\", \"head\"], \"full_body\": true}"))
    /// using (var one = new States(rig, 1, "apf", "{\"free_root\": true}"))   // or 1000 for a crowd
    /// {
    ///     one.Step(targets);                                 // 3 numbers per effector per state, world, rig units
    ///     StepReport report = one.Report(0);
    ///     one.Transforms(0, Space.World, bones);             // 7 numbers per joint: x, y, z, qx, qy, qz, qw
    /// }
    /// </code></example>
    public sealed class Rig : IDisposable
    {
        private readonly RigHandle handle;

        /// <summary>The rig of db on character (null: the database's own); settingsJson the rig's
        /// settings by name (null: defaults), e.g. {"effectors": ["right_hand"], "full_body": true}.</summary>
        public Rig(Database db, Character character = null, string settingsJson = null)
        {
            if (db == null) throw new ArgumentNullException(nameof(db));
            Library.Live(db.Handle, nameof(Database));
            Status status = character == null
                ? Native.posefield_rig_new(db.Handle, IntPtr.Zero, Library.Utf8(settingsJson), out handle)
                : Native.posefield_rig_new(db.Handle, character.Handle, Library.Utf8(settingsJson), out handle);
            Library.Check(status);
        }

        internal RigHandle Handle => handle;

        internal RigHandle Live()
        {
            Library.Live(handle, nameof(Rig));
            return handle;
        }

        private UIntPtr[] Sizes()
        {
            UIntPtr j, e;
            Library.Check(Native.posefield_rig_sizes(Live(), out j, out e));
            return new[] { j, e };
        }

        /// <summary>Joints of the character's whole rig (every pose result holds this many per state).</summary>
        public int JointCount => (int)Sizes()[0];

        /// <summary>Effectors: a step takes 3 numbers for each, per state.</summary>
        public int EffectorCount => (int)Sizes()[1];

        /// <summary>Effector k's joint name (of the character's rig).</summary>
        public string EffectorName(int k)
        {
            RigHandle h = Live();
            var index = (UIntPtr)checked((uint)k);
            return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_rig_effector_name(h, index, buf, len, out needed));
        }

        /// <summary>The rig's settings by name, as JSON.</summary>
        public string SettingsJson
        {
            get
            {
                RigHandle h = Live();
                return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_rig_settings_json(h, buf, len, out needed));
            }
        }

        public void Dispose() => handle.Dispose();
    }
}
