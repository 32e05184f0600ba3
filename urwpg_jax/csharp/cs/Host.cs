// urwpg-strategy-host: runs ONE team's C# strategy for the urwpg-jax simulator (one process per team, so a
// strategy's static fields are its own, as with the original's one AppDomain per team).
//
// Written for urwpg-jax. The protocol (docs/csharp.md, urwpg_jax/csharp/protocol.py) runs over stdin/stdout:
// frames of [u32 length][u8 type][payload], little-endian; length counts the type byte and the payload.
//   simulator -> host: HELLO (magic, version, strategy assembly, label), DECIDE (cycle, teamId, mission),
//                      ECHO (mission; the host answers with a dump of what it decoded), BYE.
//   host -> simulator: READY (version, team name), DECISIONS (count or -1 for null, codes, microseconds),
//                      EXCEPTION (type, message, full text with the C# stack trace), DUMP, ERROR.
// The strategy's own console output goes to stderr, never into the protocol stream.
using System;
using System.Collections;
using System.Collections.Generic;
using System.Diagnostics;
using System.Globalization;
using System.IO;
using System.Reflection;
using System.Text;
using Microsoft.Xna.Framework;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;

namespace URWPGSim2D.Bridge
{
    static class Protocol
    {
        public const uint Magic = 0x50575255;   // "URWP"
        public const uint Version = 1;
        public const byte Hello = 1, Decide = 2, Echo = 3, Bye = 4;
        public const byte Ready = 0x81, Decisions = 0x82, Exception = 0x83, Dump = 0x84, Error = 0x8F;
        public const string StrategyType = "URWPGSim2D.Strategy.Strategy";
    }

    /// <summary>Reads the mission message into a fresh Mission (a private deep copy for each call).</summary>
    sealed class MissionReader
    {
        readonly BinaryReader r;

        public MissionReader(BinaryReader reader) { r = reader; }

        public string Str()
        {
            int n = r.ReadInt32();
            if (n < 0) return null;
            return Encoding.UTF8.GetString(r.ReadBytes(n));
        }

        int I() { return r.ReadInt32(); }
        float F() { return r.ReadSingle(); }
        bool B() { return r.ReadByte() != 0; }
        Vector3 V() { float x = r.ReadSingle(), y = r.ReadSingle(), z = r.ReadSingle(); return new Vector3(x, y, z); }

        Decision D()
        {
            Decision d;
            d.VCode = r.ReadInt32();
            d.TCode = r.ReadInt32();
            return d;
        }

        void Vectors(List<Vector3> into)
        {
            int n = I();
            into.Clear();
            for (int i = 0; i < n; i++) into.Add(V());
        }

        void Map(Hashtable into)
        {
            int n = I();
            into.Clear();
            for (int i = 0; i < n; i++)
            {
                string k = Str();
                into[k] = Str();
            }
        }

        public Mission Mission()
        {
            Mission m = new Mission();
            m.CommonPara = CommonPara();
            int teams = I();
            for (int t = 0; t < teams; t++)
            {
                Team<RoboFish> team = new Team<RoboFish>();
                team.Para.FishCount = I();
                team.Para.MyHalfCourt = (HalfCourt)I();
                team.Para.Score = I();
                team.Para.Name = Str();
                team.Para.IsReady = B();
                int fishes = I();
                for (int j = 0; j < fishes; j++) team.Fishes.Add(Fish());
                m.TeamsRef.Add(team);
            }
            m.EnvRef = Environment();
            Map(m.HtMissionVariables);
            return m;
        }

        MissionCommonPara CommonPara()
        {
            MissionCommonPara p = new MissionCommonPara();
            p.Name = Str();
            p.TeamCount = I();
            p.FishCntPerTeam = I();
            p.TotalSeconds = I();
            p.MsPerCycle = I();
            p.RemainingCycles = I();
            p.IsRunning = B();
            p.IsPaused = B();
            p.IsShowDlgNeeded = B();
            p.Message = Str();
            p.DisplayingCycles = I();
            p.IsPauseNeeded = B();
            p.IsExchangedHalfCourt = B();
            p.IsGoalBlockNeeded = B();
            p.IsFieldInnerLinesNeeded = I();
            return p;
        }

        RoboFish Fish()
        {
            RoboFish f = new RoboFish();
            Map(f.HtFishVariables);
            f.HeadLength = I();
            f.BodyLength = I();
            f.BodyWidth = I();
            f.TailJointLength1 = I();
            f.TailJointLength2 = I();
            f.TailJointLength3 = I();
            f.TailToBodyAngle1 = F();
            f.TailToBodyAngle2 = F();
            f.TailToBodyAngle3 = F();
            f.InitPhase = F();
            f.PositionMm = V();
            f.PrePositionMm = V();
            f.BodyDirectionRad = F();
            f.PreBodyDirectionRad = F();
            f.VelocityMmPs = F();
            f.PreVelocityMmPs = F();
            f.VelocityDirectionRad = F();
            f.PreVelocityDirectionRad = F();
            f.AngularVelocityRadPs = F();
            f.PreAngularVelocityRadPs = F();
            f.Tactic = D();
            f.PreTactic = D();
            f.TargetTactic = D();
            f.CollisionModelCenterPositionMm = V();
            f.CollisionModelRadiusMm = I();
            Vectors(f.PolygonVertices);
            f.CollisionModelBodyCenterPositionMm = V();
            f.CollisionModelBodyRadiusMm = I();
            f.CollisionModelTailCenterPositionMm = V();
            f.CollisionModelTailRadiusMm = I();
            Vectors(f.LeftPectoralPolygonVertices);
            Vectors(f.RightPectoralPolygonVertices);
            Vectors(f.BodyPolygonVertices);
            Vectors(f.Tail1PolygonVertices);
            Vectors(f.Tail2PolygonVertices);
            Vectors(f.Tail3PolygonVertices);
            Vectors(f.LeftCaudalFinVertices);
            Vectors(f.RightCaudalFinVertices);
            int n = I();
            f.TransactionVectorThreshold.Clear();
            for (int i = 0; i < n; i++) f.TransactionVectorThreshold.Add(F());
            Vectors(f.PrePolygonVertices);
            n = I();
            f.Collision.Clear();
            for (int i = 0; i < n; i++) f.Collision.Add((CollisionType)I());
            f.CountDrawing = I();
            f.FishBodyRadiusMm = I();
            return f;
        }

        SimEnvironment Environment()
        {
            SimEnvironment e = new SimEnvironment();
            e.FieldInfo = FieldInfo();
            int n = I();
            for (int i = 0; i < n; i++)
            {
                Ball b = new Ball();
                b.RadiusMm = I();
                b.BorderWidthPix = I();
                b.PositionMm = V();
                b.PrePositionMm = V();
                b.VelocityMmPs = F();
                b.PreVelocityMmPs = F();
                b.VelocityDirectionRad = F();
                b.PreVelocityDirectionRad = F();
                b.AngularVelocityRadPs = F();
                b.PreAngularVelocityRadPs = F();
                b.Collision = (CollisionType)I();
                b.PreCollision = (CollisionType)I();
                e.Balls.Add(b);
            }
            n = I();
            for (int i = 0; i < n; i++)
            {
                RoundedObstacle o = new RoundedObstacle();
                o.Name = Str();
                o.IsDeletionAllowed = B();
                o.RadiusMm = I();
                o.BorderWidthPix = I();
                o.PositionMm = V();
                e.ObstaclesRound.Add(o);
            }
            n = I();
            for (int i = 0; i < n; i++)
            {
                RectangularObstacle o = new RectangularObstacle();
                o.Name = Str();
                o.IsDeletionAllowed = B();
                Rectangle(o);
                e.ObstaclesRect.Add(o);
            }
            n = I();
            for (int i = 0; i < n; i++) e.DynamicRect.Add(Dynamic());
            n = I();
            for (int i = 0; i < n; i++)
            {
                Channel c = new Channel();
                c.Name = Str();
                Rectangle(c);
                e.Channels.Add(c);
            }
            Map(e.HtEnvVariables);
            return e;
        }

        void Rectangle(RectangularStatic o)
        {
            o.LengthMm = I();
            o.WidthMm = I();
            o.DirectionRad = F();
            o.BorderWidthPix = I();
            o.PositionMm = V();
            o.LengthDirectionRad = F();
            o.CircumcircleRadiusMm = I();
            Vectors(o.PolygonVertices);
        }

        RectangularDynamic Dynamic()
        {
            RectangularDynamic o = new RectangularDynamic();
            o.Name = Str();
            o.IsDeletionAllowed = B();
            o.LengthMm = I();
            o.WidthMm = I();
            o.DirectionRad = F();
            o.BorderWidthPix = I();
            o.PositionMm = V();
            o.PrePositionMm = V();
            o.LengthDirectionRad = F();
            o.PreLengthDirectionRad = F();
            o.VelocityMmPs = F();
            o.PreVelocityMmPs = F();
            o.VelocityDirectionRad = F();
            o.PreVelocityDirectionRad = F();
            o.AngularVelocityRadPs = F();
            o.PreAngularVelocityRadPs = F();
            o.CircleTimes = I();
            o.TimesCouter = I();
            o.Collision = (CollisionType)I();
            o.PreCollision = (CollisionType)I();
            o.CircumcircleRadiusMm = I();
            Vectors(o.PolygonVertices);
            return o;
        }

        Field FieldInfo()
        {
            Field f = new Field();
            f.FieldLengthXMm = I();
            f.FieldLengthZMm = I();
            f.FieldLengthXOriMm = I();
            f.FieldLengthZOriMm = I();
            f.GoalWidthMm = I();
            f.GoalDepthMm = I();
            f.ForbiddenZoneLengthZMm = I();
            f.ForbiddenZoneLengthXMm = I();
            f.CenterCircleRadiusMm = I();
            f.OffsetHeightMm = I();
            f.OffsetWidthMm = I();
            f.MovingCircleRadiusMm = I();
            int left = I(), top = I(), right = I(), bottom = I();
            f.FieldCalculation();   // the pixel sizes of these mm sizes (the message carries no pixels)
            f.LeftMm = left;
            f.TopMm = top;
            f.RightMm = right;
            f.BottomMm = bottom;
            Vectors(f.BorderLeftTopVertices);
            Vectors(f.BorderLeftBottomVertices);
            Vectors(f.BorderRightTopVertices);
            Vectors(f.BorderRightBottomVertices);
            f.IsGoalBlockRegular = B();
            return f;
        }
    }

    /// <summary>Every public member of a decoded mission as "path value" lines (floats as their bits), so the
    /// simulator's tests can check the decoded objects field for field.</summary>
    static class Dumper
    {
        public static string Dump(object root)
        {
            StringBuilder sb = new StringBuilder();
            Walk(sb, "mission", root, 0);
            return sb.ToString();
        }

        static void Line(StringBuilder sb, string path, string value)
        {
            sb.Append(path).Append('\t').Append(value).Append('\n');
        }

        static void Walk(StringBuilder sb, string path, object v, int depth)
        {
            if (depth > 12) return;
            if (v == null) { Line(sb, path, "null"); return; }
            if (v is float) { Line(sb, path, "f" + BitConverter.ToInt32(BitConverter.GetBytes((float)v), 0).ToString("x8")); return; }
            if (v is double) { Line(sb, path, "d" + ((double)v).ToString("R", CultureInfo.InvariantCulture)); return; }
            if (v is int || v is long) { Line(sb, path, "i" + v.ToString()); return; }
            if (v is bool) { Line(sb, path, (bool)v ? "b1" : "b0"); return; }
            if (v is string) { Line(sb, path, "s" + Convert.ToBase64String(Encoding.UTF8.GetBytes((string)v))); return; }
            Type t = v.GetType();
            if (t.IsEnum) { Line(sb, path, "i" + Convert.ToInt32(v).ToString()); return; }
            if (v is Hashtable)
            {
                Hashtable h = (Hashtable)v;
                Line(sb, path + ".Count", "i" + h.Count);
                foreach (DictionaryEntry e in h)
                {
                    Walk(sb, path + "[" + Convert.ToBase64String(Encoding.UTF8.GetBytes(e.Key.ToString())) + "]", e.Value, depth + 1);
                }
                return;
            }
            if (v is IList)
            {
                IList l = (IList)v;
                Line(sb, path + ".Count", "i" + l.Count);
                for (int i = 0; i < l.Count; i++) Walk(sb, path + "[" + i + "]", l[i], depth + 1);
                return;
            }
            if (v is Array) { Line(sb, path, "array"); return; }
            if (t.Namespace != null && t.Namespace.StartsWith("System")) { Line(sb, path, "o" + t.Name); return; }
            foreach (FieldInfo f in t.GetFields(BindingFlags.Public | BindingFlags.Instance))
            {
                Walk(sb, path + "." + f.Name, f.GetValue(v), depth + 1);
            }
            foreach (PropertyInfo p in t.GetProperties(BindingFlags.Public | BindingFlags.Instance))
            {
                if (p.GetIndexParameters().Length == 0 && p.CanRead) Walk(sb, path + "." + p.Name, p.GetValue(v, null), depth + 1);
            }
        }
    }

    static class Host
    {
        static Stream output;

        // One write per frame: the simulator wakes up once, with the whole reply.
        static void Send(byte type, MemoryStream payload)
        {
            int n = payload == null ? 0 : (int)payload.Length;
            byte[] frame = new byte[5 + n];
            byte[] head = BitConverter.GetBytes((uint)(n + 1));
            Buffer.BlockCopy(head, 0, frame, 0, 4);
            frame[4] = type;
            if (n > 0) Buffer.BlockCopy(payload.GetBuffer(), 0, frame, 5, n);
            output.Write(frame, 0, frame.Length);
            output.Flush();
        }

        static void Str(BinaryWriter w, string s)
        {
            if (s == null) { w.Write(-1); return; }
            byte[] b = Encoding.UTF8.GetBytes(s);
            w.Write(b.Length);
            w.Write(b);
        }

        static void SendText(byte type, params string[] texts)
        {
            MemoryStream ms = new MemoryStream();
            BinaryWriter w = new BinaryWriter(ms);
            foreach (string s in texts) Str(w, s);
            w.Flush();
            Send(type, ms);
        }

        static byte[] ReadExactly(Stream s, int n)
        {
            byte[] buf = new byte[n];
            int got = 0;
            while (got < n)
            {
                int k = s.Read(buf, got, n - got);
                if (k <= 0) return null;
                got += k;
            }
            return buf;
        }

        static string Describe(Exception e)
        {
            return e.GetType().FullName + ": " + e.Message;
        }

        static IStrategy Load(string path, out string error)
        {
            error = null;
            Assembly asm;
            try
            {
                asm = Assembly.LoadFrom(path);
            }
            catch (Exception e)
            {
                error = "cannot load the compiled strategy " + path + ": " + Describe(e);
                return null;
            }
            Type type = asm.GetType(Protocol.StrategyType);
            if (type == null)
            {
                List<string> found = new List<string>();
                try
                {
                    foreach (Type t in asm.GetTypes())
                    {
                        if (typeof(IStrategy).IsAssignableFrom(t)) found.Add(t.FullName);
                    }
                }
                catch (ReflectionTypeLoadException) { }
                error = "the strategy has no class " + Protocol.StrategyType + " (classes implementing IStrategy: "
                        + (found.Count == 0 ? "none" : string.Join(", ", found.ToArray()))
                        + "); the original loads exactly that class: namespace URWPGSim2D.Strategy, class Strategy";
                return null;
            }
            if (!typeof(IStrategy).IsAssignableFrom(type))
            {
                error = "the class " + Protocol.StrategyType + " does not implement URWPGSim2D.StrategyLoader.IStrategy";
                return null;
            }
            try
            {
                return (IStrategy)Activator.CreateInstance(type);
            }
            catch (TargetInvocationException e)
            {
                error = "the constructor of " + Protocol.StrategyType + " raised " + e.InnerException.ToString();
            }
            catch (Exception e)
            {
                error = "cannot construct " + Protocol.StrategyType + " (it needs a public constructor without arguments): " + Describe(e);
            }
            return null;
        }

        static int Main(string[] args)
        {
            Stream input = Console.OpenStandardInput();
            output = Console.OpenStandardOutput();
            // The strategy's Console.Write goes to stderr; it must never reach the protocol stream.
            StreamWriter err = new StreamWriter(Console.OpenStandardError(), new UTF8Encoding(false));
            err.AutoFlush = true;
            Console.SetOut(err);
            Console.SetIn(TextReader.Null);
            IStrategy strategy = null;
            Stopwatch watch = new Stopwatch();
            while (true)
            {
                byte[] head = ReadExactly(input, 4);
                if (head == null) return 0;   // the simulator closed the pipe
                int length = (int)BitConverter.ToUInt32(head, 0);
                byte[] frame = length > 0 ? ReadExactly(input, length) : null;
                if (frame == null) return 0;
                BinaryReader r = new BinaryReader(new MemoryStream(frame, 1, length - 1));
                byte type = frame[0];
                if (type == Protocol.Bye) return 0;
                if (type == Protocol.Hello)
                {
                    uint magic = r.ReadUInt32(), version = r.ReadUInt32();
                    MissionReader text = new MissionReader(r);
                    string path = text.Str();
                    if (magic != Protocol.Magic || version != Protocol.Version)
                    {
                        SendText(Protocol.Error, "protocol mismatch: the simulator speaks version " + version
                                 + ", this host version " + Protocol.Version + "; delete the C# cache folder to rebuild it");
                        return 2;
                    }
                    string error;
                    strategy = Load(path, out error);
                    if (strategy == null)
                    {
                        SendText(Protocol.Error, error);
                        return 3;
                    }
                    string name = null, nameError = null;
                    try
                    {
                        name = strategy.GetTeamName();
                    }
                    catch (Exception e)
                    {
                        nameError = e.ToString();
                    }
                    MemoryStream ms = new MemoryStream();
                    BinaryWriter w = new BinaryWriter(ms);
                    w.Write(Protocol.Version);
                    w.Write((byte)(nameError == null ? 1 : 0));
                    Str(w, nameError == null ? name : nameError);
                    w.Flush();
                    Send(Protocol.Ready, ms);
                    continue;
                }
                if (type == Protocol.Echo)
                {
                    Mission m = new MissionReader(r).Mission();
                    SendText(Protocol.Dump, Dumper.Dump(m));
                    continue;
                }
                if (type == Protocol.Decide)
                {
                    if (strategy == null)
                    {
                        SendText(Protocol.Error, "DECIDE before HELLO");
                        return 2;
                    }
                    int cycle = r.ReadInt32(), teamId = r.ReadInt32();
                    Mission mission = new MissionReader(r).Mission();
                    Decision[] decisions;
                    watch.Reset();
                    watch.Start();
                    try
                    {
                        decisions = strategy.GetDecision(mission, teamId);
                    }
                    catch (Exception e)
                    {
                        watch.Stop();
                        SendText(Protocol.Exception, e.GetType().FullName, e.Message, e.ToString());
                        continue;
                    }
                    watch.Stop();
                    MemoryStream ms = new MemoryStream();
                    BinaryWriter w = new BinaryWriter(ms);
                    if (decisions == null)
                    {
                        w.Write(-1);
                    }
                    else
                    {
                        w.Write(decisions.Length);
                        foreach (Decision d in decisions)
                        {
                            w.Write(d.VCode);
                            w.Write(d.TCode);
                        }
                    }
                    w.Write((int)Math.Min(watch.Elapsed.TotalMilliseconds * 1000.0, int.MaxValue));
                    w.Write(cycle);
                    w.Flush();
                    Send(Protocol.Decisions, ms);
                    continue;
                }
                SendText(Protocol.Error, "unknown message type " + type);
                return 2;
            }
        }
    }
}
