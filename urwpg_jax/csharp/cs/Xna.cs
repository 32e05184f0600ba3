// urwpg-jax C# facade: the part of Microsoft.Xna.Framework 3.1 that URWPGSim2D strategies use.
//
// Written for urwpg-jax from the documented behaviour of XNA 3.1 (docs/csharp.md); no XNA code or binary is
// used. Every operation is float32 and rounds where XNA's does (Mono on amd64 rounds each float operation):
//   Length/Distance: (float)Math.Sqrt of the float sum of squares; Normalize multiplies by 1f/(float)Math.Sqrt;
//   v / f multiplies by 1f / f; WrapAngle is Math.IEEERemainder(a, 6.2831854820251465) then a +-2pi fix-up;
//   ToRadians multiplies by 0.0174532924f, ToDegrees by 57.2957764f.
// Compiled as the assembly Microsoft.Xna.Framework (C# 3).
using System;
using System.Globalization;

namespace Microsoft.Xna.Framework
{
    /// <summary>A 3-component float32 vector (a C# struct: copied on assignment). URWPGSim2D uses X and Z, Y = 0.</summary>
    [Serializable]
    public struct Vector3 : IEquatable<Vector3>
    {
        public float X;
        public float Y;
        public float Z;

        public Vector3(float x, float y, float z) { X = x; Y = y; Z = z; }
        public Vector3(float value) { X = value; Y = value; Z = value; }
        public Vector3(Vector2 value, float z) { X = value.X; Y = value.Y; Z = z; }

        public static Vector3 Zero { get { return new Vector3(0f, 0f, 0f); } }
        public static Vector3 One { get { return new Vector3(1f, 1f, 1f); } }
        public static Vector3 UnitX { get { return new Vector3(1f, 0f, 0f); } }
        public static Vector3 UnitY { get { return new Vector3(0f, 1f, 0f); } }
        public static Vector3 UnitZ { get { return new Vector3(0f, 0f, 1f); } }
        public static Vector3 Up { get { return new Vector3(0f, 1f, 0f); } }
        public static Vector3 Down { get { return new Vector3(0f, -1f, 0f); } }
        public static Vector3 Right { get { return new Vector3(1f, 0f, 0f); } }
        public static Vector3 Left { get { return new Vector3(-1f, 0f, 0f); } }
        public static Vector3 Forward { get { return new Vector3(0f, 0f, -1f); } }
        public static Vector3 Backward { get { return new Vector3(0f, 0f, 1f); } }

        public float Length()
        {
            float sq = X * X + Y * Y + Z * Z;
            return (float)Math.Sqrt(sq);
        }

        public float LengthSquared() { return X * X + Y * Y + Z * Z; }

        /// <summary>Normalises in place (a zero vector becomes NaN, as in XNA).</summary>
        public void Normalize()
        {
            float sq = X * X + Y * Y + Z * Z;
            float inv = 1f / (float)Math.Sqrt(sq);
            X *= inv; Y *= inv; Z *= inv;
        }

        public static Vector3 Normalize(Vector3 value) { value.Normalize(); return value; }
        public static void Normalize(ref Vector3 value, out Vector3 result) { result = value; result.Normalize(); }

        public static float Distance(Vector3 a, Vector3 b)
        {
            float dx = a.X - b.X, dy = a.Y - b.Y, dz = a.Z - b.Z;
            float sq = dx * dx + dy * dy + dz * dz;
            return (float)Math.Sqrt(sq);
        }
        public static void Distance(ref Vector3 a, ref Vector3 b, out float result) { result = Distance(a, b); }

        public static float DistanceSquared(Vector3 a, Vector3 b)
        {
            float dx = a.X - b.X, dy = a.Y - b.Y, dz = a.Z - b.Z;
            return dx * dx + dy * dy + dz * dz;
        }
        public static void DistanceSquared(ref Vector3 a, ref Vector3 b, out float result) { result = DistanceSquared(a, b); }

        public static float Dot(Vector3 a, Vector3 b) { return a.X * b.X + a.Y * b.Y + a.Z * b.Z; }
        public static void Dot(ref Vector3 a, ref Vector3 b, out float result) { result = Dot(a, b); }

        public static Vector3 Cross(Vector3 a, Vector3 b)
        {
            return new Vector3(a.Y * b.Z - a.Z * b.Y, a.Z * b.X - a.X * b.Z, a.X * b.Y - a.Y * b.X);
        }
        public static void Cross(ref Vector3 a, ref Vector3 b, out Vector3 result) { result = Cross(a, b); }

        public static Vector3 Reflect(Vector3 vector, Vector3 normal)
        {
            float d = vector.X * normal.X + vector.Y * normal.Y + vector.Z * normal.Z;
            return new Vector3(vector.X - 2f * d * normal.X, vector.Y - 2f * d * normal.Y, vector.Z - 2f * d * normal.Z);
        }

        public static Vector3 Min(Vector3 a, Vector3 b)
        {
            return new Vector3(a.X < b.X ? a.X : b.X, a.Y < b.Y ? a.Y : b.Y, a.Z < b.Z ? a.Z : b.Z);
        }

        public static Vector3 Max(Vector3 a, Vector3 b)
        {
            return new Vector3(a.X > b.X ? a.X : b.X, a.Y > b.Y ? a.Y : b.Y, a.Z > b.Z ? a.Z : b.Z);
        }

        public static Vector3 Clamp(Vector3 value, Vector3 min, Vector3 max)
        {
            return new Vector3(MathHelper.Clamp(value.X, min.X, max.X), MathHelper.Clamp(value.Y, min.Y, max.Y),
                               MathHelper.Clamp(value.Z, min.Z, max.Z));
        }

        public static Vector3 Lerp(Vector3 a, Vector3 b, float amount)
        {
            return new Vector3(a.X + (b.X - a.X) * amount, a.Y + (b.Y - a.Y) * amount, a.Z + (b.Z - a.Z) * amount);
        }

        public static Vector3 SmoothStep(Vector3 a, Vector3 b, float amount)
        {
            amount = amount > 1f ? 1f : (amount < 0f ? 0f : amount);
            amount = amount * amount * (3f - 2f * amount);
            return Lerp(a, b, amount);
        }

        public static Vector3 Negate(Vector3 value) { return new Vector3(-value.X, -value.Y, -value.Z); }
        public static Vector3 Add(Vector3 a, Vector3 b) { return new Vector3(a.X + b.X, a.Y + b.Y, a.Z + b.Z); }
        public static void Add(ref Vector3 a, ref Vector3 b, out Vector3 result) { result = a + b; }
        public static Vector3 Subtract(Vector3 a, Vector3 b) { return new Vector3(a.X - b.X, a.Y - b.Y, a.Z - b.Z); }
        public static void Subtract(ref Vector3 a, ref Vector3 b, out Vector3 result) { result = a - b; }
        public static Vector3 Multiply(Vector3 a, Vector3 b) { return new Vector3(a.X * b.X, a.Y * b.Y, a.Z * b.Z); }
        public static Vector3 Multiply(Vector3 a, float k) { return new Vector3(a.X * k, a.Y * k, a.Z * k); }
        public static void Multiply(ref Vector3 a, float k, out Vector3 result) { result = a * k; }
        public static Vector3 Divide(Vector3 a, Vector3 b) { return new Vector3(a.X / b.X, a.Y / b.Y, a.Z / b.Z); }
        public static Vector3 Divide(Vector3 a, float divider) { return a / divider; }
        public static void Divide(ref Vector3 a, float divider, out Vector3 result) { result = a / divider; }

        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.X + b.X, a.Y + b.Y, a.Z + b.Z); }
        public static Vector3 operator -(Vector3 a, Vector3 b) { return new Vector3(a.X - b.X, a.Y - b.Y, a.Z - b.Z); }
        public static Vector3 operator -(Vector3 v) { return new Vector3(-v.X, -v.Y, -v.Z); }
        public static Vector3 operator *(Vector3 a, Vector3 b) { return new Vector3(a.X * b.X, a.Y * b.Y, a.Z * b.Z); }
        public static Vector3 operator *(Vector3 v, float k) { return new Vector3(v.X * k, v.Y * k, v.Z * k); }
        public static Vector3 operator *(float k, Vector3 v) { return new Vector3(v.X * k, v.Y * k, v.Z * k); }
        public static Vector3 operator /(Vector3 a, Vector3 b) { return new Vector3(a.X / b.X, a.Y / b.Y, a.Z / b.Z); }

        /// <summary>Multiplies by the reciprocal 1f / divider, as XNA does.</summary>
        public static Vector3 operator /(Vector3 v, float divider)
        {
            float inv = 1f / divider;
            return new Vector3(v.X * inv, v.Y * inv, v.Z * inv);
        }

        public static bool operator ==(Vector3 a, Vector3 b) { return a.X == b.X && a.Y == b.Y && a.Z == b.Z; }
        public static bool operator !=(Vector3 a, Vector3 b) { return !(a == b); }

        public bool Equals(Vector3 other) { return this == other; }
        public override bool Equals(object obj) { return obj is Vector3 && this == (Vector3)obj; }
        public override int GetHashCode() { return X.GetHashCode() + Y.GetHashCode() + Z.GetHashCode(); }

        public override string ToString()
        {
            CultureInfo c = CultureInfo.CurrentCulture;
            return string.Format(c, "{{X:{0} Y:{1} Z:{2}}}", X.ToString(c), Y.ToString(c), Z.ToString(c));
        }
    }

    /// <summary>A 2-component float32 vector (XNA's Vector2: the common members).</summary>
    [Serializable]
    public struct Vector2 : IEquatable<Vector2>
    {
        public float X;
        public float Y;

        public Vector2(float x, float y) { X = x; Y = y; }
        public Vector2(float value) { X = value; Y = value; }

        public static Vector2 Zero { get { return new Vector2(0f, 0f); } }
        public static Vector2 One { get { return new Vector2(1f, 1f); } }
        public static Vector2 UnitX { get { return new Vector2(1f, 0f); } }
        public static Vector2 UnitY { get { return new Vector2(0f, 1f); } }

        public float Length() { float sq = X * X + Y * Y; return (float)Math.Sqrt(sq); }
        public float LengthSquared() { return X * X + Y * Y; }

        public void Normalize()
        {
            float sq = X * X + Y * Y;
            float inv = 1f / (float)Math.Sqrt(sq);
            X *= inv; Y *= inv;
        }

        public static Vector2 Normalize(Vector2 value) { value.Normalize(); return value; }

        public static float Distance(Vector2 a, Vector2 b)
        {
            float dx = a.X - b.X, dy = a.Y - b.Y;
            float sq = dx * dx + dy * dy;
            return (float)Math.Sqrt(sq);
        }

        public static float DistanceSquared(Vector2 a, Vector2 b)
        {
            float dx = a.X - b.X, dy = a.Y - b.Y;
            return dx * dx + dy * dy;
        }

        public static float Dot(Vector2 a, Vector2 b) { return a.X * b.X + a.Y * b.Y; }

        public static Vector2 Lerp(Vector2 a, Vector2 b, float amount)
        {
            return new Vector2(a.X + (b.X - a.X) * amount, a.Y + (b.Y - a.Y) * amount);
        }

        public static Vector2 Add(Vector2 a, Vector2 b) { return a + b; }
        public static Vector2 Subtract(Vector2 a, Vector2 b) { return a - b; }
        public static Vector2 Multiply(Vector2 a, float k) { return a * k; }
        public static Vector2 Divide(Vector2 a, float divider) { return a / divider; }
        public static Vector2 Negate(Vector2 v) { return -v; }

        public static Vector2 operator +(Vector2 a, Vector2 b) { return new Vector2(a.X + b.X, a.Y + b.Y); }
        public static Vector2 operator -(Vector2 a, Vector2 b) { return new Vector2(a.X - b.X, a.Y - b.Y); }
        public static Vector2 operator -(Vector2 v) { return new Vector2(-v.X, -v.Y); }
        public static Vector2 operator *(Vector2 a, Vector2 b) { return new Vector2(a.X * b.X, a.Y * b.Y); }
        public static Vector2 operator *(Vector2 v, float k) { return new Vector2(v.X * k, v.Y * k); }
        public static Vector2 operator *(float k, Vector2 v) { return new Vector2(v.X * k, v.Y * k); }
        public static Vector2 operator /(Vector2 a, Vector2 b) { return new Vector2(a.X / b.X, a.Y / b.Y); }

        public static Vector2 operator /(Vector2 v, float divider)
        {
            float inv = 1f / divider;
            return new Vector2(v.X * inv, v.Y * inv);
        }

        public static bool operator ==(Vector2 a, Vector2 b) { return a.X == b.X && a.Y == b.Y; }
        public static bool operator !=(Vector2 a, Vector2 b) { return !(a == b); }

        public bool Equals(Vector2 other) { return this == other; }
        public override bool Equals(object obj) { return obj is Vector2 && this == (Vector2)obj; }
        public override int GetHashCode() { return X.GetHashCode() + Y.GetHashCode(); }

        public override string ToString()
        {
            CultureInfo c = CultureInfo.CurrentCulture;
            return string.Format(c, "{{X:{0} Y:{1}}}", X.ToString(c), Y.ToString(c));
        }
    }

    /// <summary>XNA's MathHelper (float32).</summary>
    public static class MathHelper
    {
        public const float E = 2.71828175f;
        public const float Log10E = 0.434294492f;
        public const float Log2E = 1.44269502f;
        public const float Pi = 3.14159274f;
        public const float PiOver2 = 1.57079637f;
        public const float PiOver4 = 0.785398185f;
        public const float TwoPi = 6.28318548f;

        public static float ToRadians(float degrees) { return degrees * 0.0174532924f; }
        public static float ToDegrees(float radians) { return radians * 57.2957764f; }
        public static float Distance(float a, float b) { return Math.Abs(a - b); }
        public static float Min(float a, float b) { return a < b ? a : b; }
        public static float Max(float a, float b) { return a > b ? a : b; }

        public static float Clamp(float value, float min, float max)
        {
            value = value > max ? max : value;
            value = value < min ? min : value;
            return value;
        }

        public static float Lerp(float a, float b, float amount) { return a + (b - a) * amount; }

        public static float SmoothStep(float a, float b, float amount)
        {
            float t = Clamp(amount, 0f, 1f);
            return Lerp(a, b, t * t * (3f - 2f * t));
        }

        public static float Barycentric(float v1, float v2, float v3, float amount1, float amount2)
        {
            return v1 + amount1 * (v2 - v1) + amount2 * (v3 - v1);
        }

        /// <summary>The angle in (-pi, pi]: IEEE remainder by 2pi (in double), then one +-2pi step in float.</summary>
        public static float WrapAngle(float angle)
        {
            angle = (float)Math.IEEERemainder((double)angle, 6.2831854820251465);
            if (angle <= -3.14159274f)
            {
                angle += 6.28318548f;
            }
            else if (angle > 3.14159274f)
            {
                angle -= 6.28318548f;
            }
            return angle;
        }
    }
}
