// Test harness (urwpg-jax tests/test_csharp.py): calls the C# facade's Helpers, Vector3 and MathHelper with
// inputs read from stdin, one call per line, and prints each result. Floats cross as their float32 bits (hex)
// so that the test compares bit for bit.
using System;
using System.Globalization;
using Microsoft.Xna.Framework;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyHelper;

static class Probe
{
    static string[] tok;
    static int at;

    static float F()
    {
        uint bits = uint.Parse(tok[at++], NumberStyles.HexNumber, CultureInfo.InvariantCulture);
        return BitConverter.ToSingle(BitConverter.GetBytes(bits), 0);
    }

    static int I() { return int.Parse(tok[at++], CultureInfo.InvariantCulture); }
    static Vector3 V() { float x = F(), y = F(), z = F(); return new Vector3(x, y, z); }
    static string H(float f) { return BitConverter.ToUInt32(BitConverter.GetBytes(f), 0).ToString("x8"); }
    static string H(Vector3 v) { return H(v.X) + " " + H(v.Y) + " " + H(v.Z); }

    // pose (x, z), heading, speed, speed direction, turn rate, head point (x, z)
    static RoboFish Fish()
    {
        RoboFish f = new RoboFish();
        f.PositionMm = V();
        f.BodyDirectionRad = F();
        f.VelocityMmPs = F();
        f.VelocityDirectionRad = F();
        f.AngularVelocityRadPs = F();
        f.PolygonVertices[0] = V();
        return f;
    }

    static string Call(string fn)
    {
        switch (fn)
        {
            case "PoseToPose":
                {
                    Decision d; d.VCode = I(); d.TCode = I();
                    RoboFish fish = Fish();
                    Vector3 dest = V(); float dir = F(), ang = F(), dis = F(); int ms = I(); int times = I();
                    Helpers.PoseToPose(ref d, fish, dest, dir, ang, dis, ms, ref times);
                    return d.VCode + " " + d.TCode + " " + times;
                }
            case "Dribble":
                {
                    Decision d; d.VCode = I(); d.TCode = I();
                    RoboFish fish = Fish();
                    Vector3 dest = V(); float dir = F(), t1 = F(), t2 = F(), dis = F();
                    int v1 = I(), v2 = I(), cycles = I(), ms = I(); bool flag = I() != 0;
                    Helpers.Dribble(ref d, fish, dest, dir, t1, t2, dis, v1, v2, cycles, ms, flag);
                    return d.VCode + " " + d.TCode;
                }
            case "GetAngleDegree": return H(Helpers.GetAngleDegree(V()));
            case "WrapAngle": return H(MathHelper.WrapAngle(F()));
            case "ToRadians": return H(MathHelper.ToRadians(F()));
            case "ToDegrees": return H(MathHelper.ToDegrees(F()));
            case "Length": return H(V().Length());
            case "Normalize": return H(Vector3.Normalize(V()));
            case "NormalizeInPlace": { Vector3 v = V(); v.Normalize(); return H(v); }
            case "Distance": { Vector3 a = V(), b = V(); return H(Vector3.Distance(a, b)); }
            case "Dot": { Vector3 a = V(), b = V(); return H(Vector3.Dot(a, b)); }
            case "DivideScalar": { Vector3 a = V(); float k = F(); return H(a / k); }
            case "MultiplyScalar": { Vector3 a = V(); float k = F(); return H(k * a); }
            case "Lerp": { Vector3 a = V(), b = V(); float t = F(); return H(Vector3.Lerp(a, b, t)); }
            case "World2Local":
                {
                    float theta = F(); Vector3 ori = V(), world = V(); Vector3 local = new Vector3();
                    UrwpgSimHelper.CoordinateTransformation(theta, ori, ref local, world);
                    return H(local);
                }
        }
        return "unknown " + fn;
    }

    static int Main()
    {
        string line;
        while ((line = Console.ReadLine()) != null)
        {
            tok = line.Split(new char[] { ' ' }, StringSplitOptions.RemoveEmptyEntries);
            if (tok.Length == 0) continue;
            at = 1;
            Console.WriteLine(Call(tok[0]));
        }
        return 0;
    }
}
