// Drives one character state along a figure-eight and writes every frame's results in the C program's
// format (bindings/c/figure8.c says it), for tests/test_ffi.py to compare with Python's Solver.
using System;
using System.IO;
using System.Text;
using Posefield;

static class Figure8
{
    public static int Run(string[] args)
    {
        if (args.Length < 6)
        {
            Console.Error.WriteLine("usage: figure8 DATABASE CHARACTER RIG_SETTINGS_JSON SETTINGS_JSON OUT [FRAMES]");
            return 2;
        }
        int frames = args.Length > 6 ? int.Parse(args[6]) : 90;
        using (var db = Database.FromBytes(File.ReadAllBytes(args[1])))
        using (var character = Character.Load(args[2]))
        using (var rig = new Rig(db, character, args[3]))
        using (var solver = new States(rig, 1, "apf", args[4]))
        using (var out_ = new BinaryWriter(File.Create(args[5])))
        {
            int joints = rig.JointCount, effectors = rig.EffectorCount;
            double cmPerUnit = character.CmPerUnit;
            int up = character.Up == UpAxis.Z ? 2 : 1;
            double[] start = solver.EffectorPositions();
            var targets = new double[3 * effectors];
            var rotations = new double[4 * joints];
            var transforms = new double[7 * joints];
            out_.Write(Encoding.ASCII.GetBytes("PFF8"));
            foreach (int v in new[] { 1, frames, joints, effectors }) out_.Write((uint)v);
            for (int f = 0; f < frames; f++)
            {
                double t = 6.283185307179586 * f / frames;
                for (int k = 0; k < effectors; k++)
                {
                    double phase = t + k;
                    Array.Copy(start, 3 * k, targets, 3 * k, 3);
                    targets[3 * k] += 12.0 * Math.Sin(phase) / cmPerUnit;
                    targets[3 * k + up] += 8.0 * Math.Sin(2.0 * phase) / cmPerUnit;
                }
                solver.Step(targets);
                StepReport r = solver.Report(0);
                solver.Rotations(0, rotations);
                solver.Transforms(0, Space.World, transforms);
                double[] report = { r.Iterations, r.ResidualCm, r.ReachedFlag, r.Candidates, r.OrientationErrorDeg, r.LookAtErrorDeg };
                foreach (double[] values in new[] { targets, rotations, transforms, solver.Residuals(), report })
                    foreach (double v in values) out_.Write(v);
            }
            Console.WriteLine($"{frames} frames, {joints} joints, {effectors} effector(s) -> {args[5]}");
        }
        return 0;
    }
}
