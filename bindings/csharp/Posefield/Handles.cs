// What the binding shares: the status codes, the exception a failed call becomes, the SafeHandle
// each native object is owned by, and the conversions to the ABI's text and lengths.
using System;
using System.Runtime.InteropServices;
using System.Text;

namespace Posefield
{
    /// <summary>What a native call did (the header's PosefieldStatus).</summary>
    public enum Status
    {
        Ok = 0, NullPointer = 1, InvalidHandle = 2, WrongLength = 3, InvalidArgument = 4, Io = 5,
        Bvh = 6, Gltf = 7, Rig = 8, Database = 9, Mismatch = 10, Busy = 11, Panic = 12,
    }

    /// <summary>A space results are given in.</summary>
    public enum Space : uint { World = 0, Model = 1, Local = 2 }

    /// <summary>What a step does with the root: keep it, take it given, or take its ground.</summary>
    public enum RootMode : uint { Keep = 0, Given = 1, Ground = 2 }

    /// <summary>A rig's up axis.</summary>
    public enum UpAxis : uint { Y = 1, Z = 2 }

    /// <summary>What one step did (the header's PosefieldStepReport, field for field).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct StepReport
    {
        public ulong Iterations;
        public double ResidualCm;
        public ulong Candidates;
        public double OrientationErrorDeg;
        public double LookAtErrorDeg;
        public uint ReachedFlag;
        /// <summary>Every target was met (within 0.5 cm); false means valid but out of reach.</summary>
        public bool Reached => ReachedFlag != 0;
    }

    /// <summary>A native call that did not succeed: its status and the library's message.</summary>
    public sealed class PosefieldException : Exception
    {
        public Status Status { get; }
        public PosefieldException(Status status, string message) : base($"{status}: {message}") { Status = status; }
    }

    /// <summary>Owns one native object; releasing it calls the library's free function.</summary>
    internal abstract class PosefieldHandle : SafeHandle
    {
        protected PosefieldHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid => handle == IntPtr.Zero;
    }

    internal sealed class DatabaseHandle : PosefieldHandle
    {
        protected override bool ReleaseHandle() => Native.posefield_database_free(handle) == Status.Ok;
    }

    internal sealed class CharacterHandle : PosefieldHandle
    {
        protected override bool ReleaseHandle() => Native.posefield_character_free(handle) == Status.Ok;
    }

    internal sealed class RigHandle : PosefieldHandle
    {
        protected override bool ReleaseHandle() => Native.posefield_rig_free(handle) == Status.Ok;
    }

    internal sealed class StatesHandle : PosefieldHandle
    {
        protected override bool ReleaseHandle() => Native.posefield_states_free(handle) == Status.Ok;
    }

    /// <summary>The library as a whole.</summary>
    public static class Library
    {
        /// <summary>The ABI version the binding was written for (the header's POSEFIELD_ABI_VERSION).</summary>
        public const uint AbiVersion = 1;

        /// <summary>How many native objects are live (a program that disposed all it made sees 0).</summary>
        public static int LiveHandles
        {
            get { UIntPtr n; Check(Native.posefield_live_handles(out n)); return (int)n; }
        }

        /// <summary>Throws when the library is not the version this binding was written for.</summary>
        public static void CheckVersion()
        {
            uint version;
            Check(Native.posefield_abi_version(out version));
            if (version != AbiVersion)
                throw new InvalidOperationException($"libposefield_ffi has ABI version {version}; this binding needs {AbiVersion}");
        }

        /// <summary>Throws a PosefieldException with this thread's last error when status is not Ok.</summary>
        internal static void Check(Status status)
        {
            if (status != Status.Ok) throw new PosefieldException(status, LastError());
        }

        internal static string LastError() => Text(Native.posefield_last_error_message);

        /// <summary>Text a native call writes: its size asked first, then the text itself.</summary>
        internal static string Text(Native.TextCall call)
        {
            UIntPtr needed;
            Status status = call(null, UIntPtr.Zero, out needed);
            if (status != Status.Ok) throw new PosefieldException(status, "could not read text from libposefield_ffi");
            var buf = new byte[(int)needed];
            Check(call(buf, needed, out needed));
            return Encoding.UTF8.GetString(buf, 0, buf.Length - 1);
        }

        internal static byte[] Utf8(string text) => text == null ? null : Encoding.UTF8.GetBytes(text + "\0");

        internal static UIntPtr Length(Array values) => (UIntPtr)(values == null ? 0 : values.Length);

        internal static void Live(SafeHandle handle, string what)
        {
            if (handle.IsClosed) throw new ObjectDisposedException(what, $"this {what} was disposed");
        }
    }
}
