// Character states on one Rig, each its own pose, root and settings, stepped together in one call:
// one state is a solver, many a crowd. Results come out of one state (its index) or of every state
// in turn (States.All) into the caller's array. One thread at a time (another thread's call
// meanwhile is a PosefieldException with Status.Busy); many States on one Rig step on as many
// threads at once.
using System;

namespace Posefield
{
    /// <summary>One or many characters on a Rig: each Step moves every state's pose toward its targets.</summary>
    public sealed class States : IDisposable
    {
        /// <summary>In place of a state's index: every state, in turn (the header's POSEFIELD_ALL_STATES).</summary>
        public const int All = -1;

        private readonly StatesHandle handle;

        /// <summary>count states on rig; method "apf", "dls" or "nearest"; settingsJson each
        /// character's own settings by name (null: defaults); threads the handle's own pool (0: one
        /// per core, shared).</summary>
        public States(Rig rig, int count = 1, string method = "apf", string settingsJson = null, int threads = 0)
        {
            if (rig == null) throw new ArgumentNullException(nameof(rig));
            var n = (UIntPtr)checked((uint)count);
            var t = (UIntPtr)checked((uint)threads);
            Library.Check(Native.posefield_states_new(rig.Live(), Library.Utf8(method), Library.Utf8(settingsJson), n, t, out handle));
        }

        private StatesHandle Live()
        {
            Library.Live(handle, nameof(States));
            return handle;
        }

        private static UIntPtr Index(int index) => index == All ? UIntPtr.Subtract(UIntPtr.Zero, 1) : (UIntPtr)checked((uint)index);

        private UIntPtr[] Sizes()
        {
            UIntPtr c, j, e;
            Library.Check(Native.posefield_states_sizes(Live(), out c, out j, out e));
            return new[] { c, j, e };
        }

        /// <summary>The states the handle holds.</summary>
        public int Count => (int)Sizes()[0];

        /// <summary>Joints of the character's whole rig, per state.</summary>
        public int JointCount => (int)Sizes()[1];

        /// <summary>Effectors per state: a step takes 3 numbers for each.</summary>
        public int EffectorCount => (int)Sizes()[2];

        /// <summary>State index's settings by name (the rig's and its own), as JSON.</summary>
        public string SettingsJson(int index = 0)
        {
            StatesHandle h = Live();
            UIntPtr at = Index(index);
            return Library.Text((byte[] buf, UIntPtr len, out UIntPtr needed) => Native.posefield_states_settings_json(h, at, buf, len, out needed));
        }

        /// <summary>State index's (or every state's) own settings with settingsJson merged in.</summary>
        public void SetSettings(int index, string settingsJson) =>
            Library.Check(Native.posefield_states_set_settings(Live(), Index(index), Library.Utf8(settingsJson)));

        /// <summary>One time step of every state toward targets (3 numbers per effector per state), the roots kept.</summary>
        public void Step(double[] targets) =>
            Library.Check(Native.posefield_states_step(Live(), targets, Library.Length(targets), null, UIntPtr.Zero, 1.0, null, UIntPtr.Zero,
                RootMode.Keep, null, UIntPtr.Zero));

        /// <summary>One time step with aims: orientations (4 per effector per state, x, y, z, w; 4 zeros
        /// for none; null), a look-at point (3, 3 per state, or null), and the roots given (7 per
        /// state), their ground, or kept (null).</summary>
        public void Step(double[] targets, double[] orientations, double orientationWeight, double[] lookAt, RootMode rootMode, double[] roots) =>
            Library.Check(Native.posefield_states_step(Live(), targets, Library.Length(targets), orientations, Library.Length(orientations),
                orientationWeight, lookAt, Library.Length(lookAt), rootMode, roots, Library.Length(roots)));

        /// <summary>State index (or every state) back to the neutral pose at root (7 numbers), or at the default root (null).</summary>
        public void Reset(int index = All, double[] root = null) =>
            Library.Check(Native.posefield_states_reset(Live(), Index(index), root, Library.Length(root)));

        /// <summary>What state index's last step did.</summary>
        public StepReport Report(int index = 0)
        {
            var out_ = new StepReport[1];
            Reports(index, out_);
            return out_[0];
        }

        /// <summary>What the last step did, of state index (or of every state) into output.</summary>
        public void Reports(int index, StepReport[] output) =>
            Library.Check(Native.posefield_states_reports(Live(), Index(index), output, Library.Length(output)));

        /// <summary>Local rotations (x, y, z, w per joint) of state index (or of every state) into output.</summary>
        public void Rotations(int index, double[] output) =>
            Library.Check(Native.posefield_states_rotations(Live(), Index(index), output, Library.Length(output)));

        public double[] Rotations(int index = 0) { var out_ = new double[4 * JointCount * Of(index)]; Rotations(index, out_); return out_; }

        /// <summary>Local translations (3 per joint) of state index (or of every state) into output.</summary>
        public void Translations(int index, double[] output) =>
            Library.Check(Native.posefield_states_translations(Live(), Index(index), output, Library.Length(output)));

        /// <summary>Every joint's transform in space (x, y, z, qx, qy, qz, qw per joint) of state index (or of every state) into output.</summary>
        public void Transforms(int index, Space space, double[] output) =>
            Library.Check(Native.posefield_states_transforms(Live(), Index(index), space, output, Library.Length(output)));

        public double[] Transforms(Space space, int index = 0) { var out_ = new double[7 * JointCount * Of(index)]; Transforms(index, space, out_); return out_; }

        /// <summary>Each effector's distance to its target after the last step, cm, of state index (or of every state) into output.</summary>
        public void Residuals(int index, double[] output) =>
            Library.Check(Native.posefield_states_residuals(Live(), Index(index), output, Library.Length(output)));

        public double[] Residuals(int index = 0) { var out_ = new double[EffectorCount * Of(index)]; Residuals(index, out_); return out_; }

        /// <summary>Each effector's world position now (3 per effector), of state index (or of every state).</summary>
        public double[] EffectorPositions(int index = 0)
        {
            var out_ = new double[3 * EffectorCount * Of(index)];
            Library.Check(Native.posefield_states_effector_positions(Live(), Index(index), out_, Library.Length(out_)));
            return out_;
        }

        /// <summary>The root's world transform now (x, y, z, qx, qy, qz, qw), of state index (or of every state).</summary>
        public double[] Roots(int index = 0)
        {
            var out_ = new double[7 * Of(index)];
            Library.Check(Native.posefield_states_roots(Live(), Index(index), out_, Library.Length(out_)));
            return out_;
        }

        private int Of(int index) => index == All ? Count : 1;

        public void Dispose() => handle.Dispose();
    }
}
