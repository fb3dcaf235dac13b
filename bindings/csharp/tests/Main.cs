// The C# binding's test program: `figure8 ...` or `bad-input ...` (tests/test_ffi.py runs both).
using System;

static class Program
{
    static int Main(string[] args)
    {
        switch (args.Length > 0 ? args[0] : "")
        {
            case "figure8": return Figure8.Run(args);
            case "bad-input": return BadInput.Run(args);
            default:
                Console.Error.WriteLine("usage: PosefieldTests.exe figure8|bad-input ...");
                return 2;
        }
    }
}
