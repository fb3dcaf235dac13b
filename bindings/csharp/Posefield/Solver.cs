// A solver: one character's pose kept across steps. One thread at a time (another thread's call
// meanwhile is a PosefieldException with Status.Busy); many solvers on one Database step on as
// many threads at once.
using System;

namespace Posefield
{
    /// <summary>Potential-field guided IK for one character: each Step moves its pose toward the targets.</summary>
    /// <example><code>
    /// using (var db = Database.Load("three.pfdb"))
    /// using (var cc = Character.Load("character.bvh"))
    /// using (var solver = new Solver(db, cc, "apf",
    ///     "{\"effectors\": [\"right_hand\", \"left_hand\", \"head\"], \"full_body\": true, \"free_root\": true}"))
    /// {
    ///     StepReport report = solver.Step(targets);          // 3 numbers per effector, world, rig units
    ///     solver.Transforms(Space.World, bones);              // 7 numbers per joint: x, y, z, qx, qy, qz, qw
    /// }
    /// </code></example>
    public sealed class Solver : IDisposable
    {
        private readonly SolverHandle handle;

        /// <summary>A solver on db animating character (null: the database's own); method "apf",
        /// "dls" or "nearest"; settingsJson the settings by name (null: defaults), as Python's keywords.</summary>
        public Solver(Database db, Character character = null, string method = "apf", string settingsJson = null)
        {
            if (db == null) throw new ArgumentNullException(nameof(db));
            Library.Live(db.Handle, nameof(Database));
            Status status = character == null
                ? Native.posefield_solver_new(db.Handle, IntPtr.Zero, Library.Utf8(method), Library.Utf8(settingsJson), out handle)
                : Native.posefield_solver_new(db.Handle, character.Handle, Library.Utf8(method), Library.Utf8(settingsJson), out handle);
            Library.Check(status);
        }

        private SolverHandle Live()
        {
            Library.Live(handle, nameof(Solver));
            return handle;
        }

        /// <summary>Joints of the character's whole rig.</summary>
        public int JointCount { get { UIntPtr n; Library.Check(Native.posefield_solver_joint_count(Live(), out n)); return (int)n; } }

        /// <summary>Effectors: a step takes 3 numbers for each.</summary>
        public int EffectorCount { get { UIntPtr n; Library.Check(Native.posefield_solver_effector_count(Live(), out n)); return (int)n; } }

        /// <summary>Effector k's joint name (of the character's rig).</summary>
        public string EffectorName(int k)
        {
            SolverHandle h = Live();
            var index = (UIntPtr)checked((uint)k);
            return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_solver_effector_name(h, index, buf, len, out needed));
        }

        /// <summary>Every setting by name, as JSON.</summary>
        public string SettingsJson
        {
            get
            {
                SolverHandle h = Live();
                return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_solver_settings_json(h, buf, len, out needed));
            }
        }

        /// <summary>One time step toward targets (3 numbers per effector), the root kept.</summary>
        public StepReport Step(double[] targets)
        {
            StepReport report;
            Library.Check(Native.posefield_solver_step(Live(), targets, Library.Length(targets), out report));
            return report;
        }

        /// <summary>One time step with aims: orientations (4 per effector, x, y, z, w; 4 zeros for
        /// none; null), a look-at point (3 or null), and the root given, its ground, or kept.</summary>
        public StepReport Step(double[] targets, double[] orientations, double orientationWeight, double[] lookAt, RootMode rootMode, double[] root)
        {
            StepReport report;
            Library.Check(Native.posefield_solver_step_aimed(Live(), targets, Library.Length(targets), orientations, Library.Length(orientations),
                orientationWeight, lookAt, Library.Length(lookAt), rootMode, root, Library.Length(root), out report));
            return report;
        }

        /// <summary>Back to the neutral pose at root (7 numbers), or at the default root (null).</summary>
        public void Reset(double[] root = null) => Library.Check(Native.posefield_solver_reset(Live(), root, Library.Length(root)));

        /// <summary>Local rotations (x, y, z, w per joint) into output (4 × joints).</summary>
        public void Rotations(double[] output) => Library.Check(Native.posefield_solver_rotations(Live(), output, Library.Length(output)));

        public double[] Rotations() { var out_ = new double[4 * JointCount]; Rotations(out_); return out_; }

        /// <summary>Local translations (3 per joint) into output.</summary>
        public void Translations(double[] output) => Library.Check(Native.posefield_solver_translations(Live(), output, Library.Length(output)));

        /// <summary>Every joint's transform in space (x, y, z, qx, qy, qz, qw per joint) into output (7 × joints).</summary>
        public void Transforms(Space space, double[] output) => Library.Check(Native.posefield_solver_transforms(Live(), space, output, Library.Length(output)));

        public double[] Transforms(Space space) { var out_ = new double[7 * JointCount]; Transforms(space, out_); return out_; }

        /// <summary>Each effector's distance to its target after the last step, cm.</summary>
        public double[] Residuals()
        {
            var out_ = new double[EffectorCount];
            Library.Check(Native.posefield_solver_residuals(Live(), out_, Library.Length(out_)));
            return out_;
        }

        /// <summary>Each effector's world position now (3 per effector).</summary>
        public double[] EffectorPositions()
        {
            var out_ = new double[3 * EffectorCount];
            Library.Check(Native.posefield_solver_effector_positions(Live(), out_, Library.Length(out_)));
            return out_;
        }

        /// <summary>The root's world transform now: x, y, z, qx, qy, qz, qw.</summary>
        public double[] Root()
        {
            var out_ = new double[7];
            Library.Check(Native.posefield_solver_root(Live(), out_, Library.Length(out_)));
            return out_;
        }

        public void Dispose() => handle.Dispose();
    }

    /// <summary>Many characters on one database, stepped together on threads of the batch's own;
    /// each steps exactly as a lone Solver would.</summary>
    public sealed class SolverBatch : IDisposable
    {
        private readonly BatchHandle handle;

        /// <summary>count characters; threads 0: one per core, shared.</summary>
        public SolverBatch(Database db, int count, Character character = null, string method = "apf", string settingsJson = null, int threads = 0)
        {
            if (db == null) throw new ArgumentNullException(nameof(db));
            var n = (UIntPtr)checked((uint)count);
            var t = (UIntPtr)checked((uint)threads);
            Status status = character == null
                ? Native.posefield_batch_new(db.Handle, IntPtr.Zero, Library.Utf8(method), Library.Utf8(settingsJson), n, t, out handle)
                : Native.posefield_batch_new(db.Handle, character.Handle, Library.Utf8(method), Library.Utf8(settingsJson), n, t, out handle);
            Library.Check(status);
        }

        private BatchHandle Live()
        {
            Library.Live(handle, nameof(SolverBatch));
            return handle;
        }

        private UIntPtr[] Sizes()
        {
            UIntPtr c, j, e;
            Library.Check(Native.posefield_batch_sizes(Live(), out c, out j, out e));
            return new[] { c, j, e };
        }

        public int Count => (int)Sizes()[0];
        public int JointCount => (int)Sizes()[1];
        public int EffectorCount => (int)Sizes()[2];

        /// <summary>Every character's step: targets 3 per effector per character; roots 7 per character, or null to keep them.</summary>
        public void Step(double[] targets, double[] roots = null) =>
            Library.Check(Native.posefield_batch_step(Live(), targets, Library.Length(targets), roots, Library.Length(roots)));

        /// <summary>Every character's local rotations (4 per joint per character) into output.</summary>
        public void Rotations(double[] output) => Library.Check(Native.posefield_batch_rotations(Live(), output, Library.Length(output)));

        public void Transforms(Space space, double[] output) => Library.Check(Native.posefield_batch_transforms(Live(), space, output, Library.Length(output)));

        public void Residuals(double[] output) => Library.Check(Native.posefield_batch_residuals(Live(), output, Library.Length(output)));

        public void Reports(StepReport[] output) => Library.Check(Native.posefield_batch_reports(Live(), output, Library.Length(output)));

        /// <summary>Back to the neutral pose: every character (index -1) or one.</summary>
        public void Reset(int index = -1) =>
            Library.Check(Native.posefield_batch_reset(Live(), index < 0 ? UIntPtr.Subtract(UIntPtr.Zero, 1) : (UIntPtr)checked((uint)index)));

        public void Dispose() => handle.Dispose();
    }
}
