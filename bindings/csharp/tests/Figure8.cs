// Drives a Solver along a figure-eight and writes every frame's results in the C program's
// format (bindings/c/figure8.c says it), for tests/test_ffi.py to compare with Python's Solver.
using System;
using System.IO;
using System.Text;
using Posefield;

static class Figure8
{
    public static int Run(string[] args)
    {
        if (args.Length < 5)
        {
            Console.Error.WriteLine("usage: figure8 DATABASE CHARACTER SETTINGS_JSON OUT [FRAMES]");
            return 2;
        }
        int frames = args.Length > 5 ? int.Parse(args[5]) : 90;
        using (var db = Database.FromBytes(File.ReadAllBytes(args[1])))
        using (var character = Character.Load(args[2]))
        using (var solver = new Solver(db, character, "apf", args[3]))
        using (var out_ = new BinaryWriter(File.Create(args[4])))
        {
            int joints = solver.JointCount, effectors = solver.EffectorCount;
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
                StepReport r = solver.Step(targets);
                solver.Rotations(rotations);
                solver.Transforms(Space.World, transforms);
                double[] report = { r.Iterations, r.ResidualCm, r.ReachedFlag, r.Candidates, r.OrientationErrorDeg, r.LookAtErrorDeg };
                foreach (double[] values in new[] { targets, rotations, transforms, solver.Residuals(), report })
                    foreach (double v in values) out_.Write(v);
            }
            Console.WriteLine($"{frames} frames, {joints} joints, {effectors} effector(s) -> {args[4]}");
        }
        return 0;
    }
}
