// Bad input through the C# binding: null and disposed handles, wrong lengths, NaN, a truncated
// database, a character without hands, and threads. Each is an exception carrying the library's
// status and message (or ObjectDisposedException for a disposed object), never a crash.
using System;
using System.IO;
using System.Runtime.InteropServices;
using System.Threading;
using Posefield;

static class BadInput
{
    static int failures = 0;

    [DllImport("posefield_ffi", EntryPoint = "posefield_states_sizes")]
    static extern Status RawSizes(IntPtr states, out UIntPtr count, out UIntPtr joints, out UIntPtr effectors);

    static void Expect(bool condition, string what)
    {
        if (condition) return;
        Console.Error.WriteLine("FAILED: " + what);
        failures++;
    }

    /// <summary>action throws a PosefieldException of status whose message says `says`.</summary>
    static void Throws(Action action, Status status, string says, string what)
    {
        try
        {
            action();
            Expect(false, what + ": no exception");
        }
        catch (PosefieldException e)
        {
            Expect(e.Status == status && e.Message.Contains(says), $"{what}: {e.Status} '{e.Message}', expected {status} saying '{says}'");
        }
    }

    static void Disposed(Action action, string what)
    {
        try
        {
            action();
            Expect(false, what + ": no exception");
        }
        catch (ObjectDisposedException) { }
    }

    static void NullHandles(Database db)
    {
        UIntPtr c, j, e;
        Status status = RawSizes(IntPtr.Zero, out c, out j, out e);
        Expect(status == Status.NullPointer, "a null handle through the ABI is NullPointer, got " + status);
        Throws(() => Library.Check(status), Status.NullPointer, "states is null", "its message");
        try { new Rig(null); Expect(false, "new Rig(null)"); } catch (ArgumentNullException) { }
        try { new States(null); Expect(false, "new States(null)"); } catch (ArgumentNullException) { }
    }

    static void WrongLengthsAndNaN(Database db)
    {
        using (var rig = new Rig(db))
        using (var solver = new States(rig))
        {
            double[] hand = solver.EffectorPositions();
            solver.Step(new[] { hand[0] + 5, hand[1] + 5, hand[2] });
            double[] before = solver.Rotations();
            Throws(() => solver.Step(new double[6]), Status.WrongLength, "targets: 6 given, 3", "six numbers for one effector");
            Throws(() => solver.Step(null), Status.WrongLength, "targets: 0 given", "no targets");
            Throws(() => solver.Step(new[] { double.NaN, 0, 0 }), Status.InvalidArgument, "target must be finite", "a NaN target");
            Throws(() => solver.Step(hand, null, 1.0, null, RootMode.Given, new double[] { 0, 0, 0, double.NaN, 0, 0, 1 }),
                Status.InvalidArgument, "root rotation must be a finite", "a NaN root");
            Throws(() => solver.Step(hand, new double[3], 1.0, null, RootMode.Keep, null), Status.WrongLength, "orientations: 3 given", "3 numbers of orientation");
            // A NaN or infinite orientation weight is refused, with or without an orientation.
            foreach (double weight in new[] { double.NaN, double.PositiveInfinity })
                foreach (double[] orientations in new[] { null, new double[] { 0, 0, 0, 1 } })
                    Throws(() => solver.Step(hand, orientations, weight, null, RootMode.Keep, null), Status.InvalidArgument,
                        "orientation_weight must be finite and non-negative", $"orientation weight {weight}");
            Throws(() => solver.Rotations(0, new double[4]), Status.WrongLength, "out: 4 given", "a short buffer");
            Throws(() => solver.Rotations(1), Status.InvalidArgument, "state 1 out of range", "a state not there");
            Throws(() => new States(rig, 1, "fastest"), Status.InvalidArgument, "methods are: apf, dls, nearest", "an unknown method");
            Throws(() => new States(rig, 1, "apf", "{\"max_iteratons\": 3}"), Status.InvalidArgument, "max_iteratons", "a misspelt setting");
            Throws(() => new States(rig, 1, "apf", "{\"full_body\": true}"), Status.InvalidArgument, "full_body cannot change per character", "a rig's setting on a state");
            Throws(() => new Rig(db, null, "{\"max_iterations\": 3}"), Status.InvalidArgument, "setting max_iterations is each character's own", "a state's setting on a rig");
            double[] after = solver.Rotations();
            bool same = before.Length == after.Length;
            for (int i = 0; same && i < before.Length; i++) same = BitConverter.DoubleToInt64Bits(before[i]) == BitConverter.DoubleToInt64Bits(after[i]);
            Expect(same, "failed steps leave the pose as it was");
        }
    }

    static void TruncatedDatabase(string path)
    {
        byte[] bytes = File.ReadAllBytes(path);
        Array.Resize(ref bytes, bytes.Length / 2);
        Throws(() => Database.FromBytes(bytes), Status.Database, "truncated or corrupted", "half a database");
        Throws(() => Database.Load("/nonexistent/poses.pfdb"), Status.Io, "/nonexistent/poses.pfdb", "a missing file");
    }

    static void CharacterWithoutHands(Database db)
    {
        string[] names = { "Hips", "Spine", "Chest", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot" };
        int[] parents = { -1, 0, 1, 2, 3, 0, 5, 6, 0, 8, 9 };
        double[] offsets = { 0, 100, 0, 0, 10, 0, 0, 15, 0, 0, 20, 0, 0, 10, 0, 10, -5, 0, 0, -45, 0, 0, -40, 0, -10, -5, 0, 0, -45, 0, 0, -40, 0 };
        Throws(() => Character.FromJoints(names, parents, new double[30], "cm", "y"), Status.WrongLength, "offsets: 30 given", "short offsets");
        using (var handless = Character.FromJoints(names, parents, offsets, "cm", "y"))
        {
            Expect(handless.JointCount == 11 && handless.JointName(4) == "Head" && handless.RoleJoint("right_hand") == -1, "the joint table reads back");
            Throws(() => new Rig(db, handless), Status.Rig, "right_hand", "a character without hands");
        }
    }

    static void UseAfterDispose(Database db, string characterPath)
    {
        var character = Character.Load(characterPath);
        var rig = new Rig(db, character);
        character.Dispose();
        var solver = new States(rig);
        var crowd = new States(rig, 3, "apf", null, 1);
        rig.Dispose();
        Expect(solver.JointCount > 50, "states outlive their rig's and character's handles");
        Disposed(() => { int n = character.JointCount; }, "a disposed character");
        Disposed(() => { int n = rig.JointCount; }, "a disposed rig");
        Disposed(() => new States(rig), "states on a disposed rig");
        solver.Dispose();
        solver.Dispose();
        Disposed(() => solver.Step(new double[3]), "a disposed state's step");
        Disposed(() => solver.Rotations(), "a disposed state's rotations");
        Expect(crowd.Count == 3, "a crowd of 3");
        crowd.Dispose();
        Disposed(() => crowd.Step(new double[9]), "a disposed crowd");
    }

    /// <summary>States on one rig step on several threads at once as they do alone.</summary>
    static void Threads(Database db)
    {
        const int threads = 4, frames = 30;
        using (var rig = new Rig(db))
            Threads(rig, threads, frames);
    }

    static void Threads(Rig rig, int threads, int frames)
    {
        Func<int, double[][]> run = k =>
        {
            using (var solver = new States(rig))
            {
                double[] hand = solver.EffectorPositions();
                var out_ = new double[frames][];
                for (int f = 0; f < frames; f++)
                {
                    solver.Step(new[] { hand[0] + 0.3 * f, hand[1] + 0.2 * f * (k + 1), hand[2] + k });
                    out_[f] = solver.Rotations();
                }
                return out_;
            }
        };
        var alone = new double[threads][][];
        var together = new double[threads][][];
        for (int k = 0; k < threads; k++) alone[k] = run(k);
        var workers = new Thread[threads];
        for (int k = 0; k < threads; k++)
        {
            int mine = k;
            workers[k] = new Thread(() => together[mine] = run(mine));
            workers[k].Start();
        }
        foreach (var w in workers) w.Join();
        for (int k = 0; k < threads; k++)
            for (int f = 0; f < frames; f++)
                for (int i = 0; i < alone[k][f].Length; i++)
                    if (alone[k][f][i] != together[k][f][i]) { Expect(false, $"thread {k} frame {f} differs"); return; }
    }

    public static int Run(string[] args)
    {
        if (args.Length < 3)
        {
            Console.Error.WriteLine("usage: bad-input DATABASE CHARACTER");
            return 2;
        }
        Library.CheckVersion();
        using (var db = Database.Load(args[1]))
        {
            NullHandles(db);
            WrongLengthsAndNaN(db);
            TruncatedDatabase(args[1]);
            CharacterWithoutHands(db);
            UseAfterDispose(db, args[2]);
            Threads(db);
        }
        Expect(Library.LiveHandles == 0, "every handle freed, " + Library.LiveHandles + " live");
        Console.WriteLine($"bad-input: {failures} failure(s)");
        return failures == 0 ? 0 : 1;
    }
}
