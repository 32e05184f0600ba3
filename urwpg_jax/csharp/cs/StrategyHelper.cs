// urwpg-jax C# facade: URWPGSim2D.StrategyHelper, the official PoseToPose / Dribble helpers (spec 7).
//
// Written for urwpg-jax from the behaviour described in spec 7 and implemented, operation by operation, in
// urwpg_jax/helpers.py (tested there against 107 calls recorded from the shipped StrategyHelper.dll; the same
// calls test this file). Terms the original computes in double are double here, float terms are float, and the
// gear searches stop where the original's loops do. A strategy project that brings its own StrategyHelper.cs
// (namespace URWPGSim2D.StrategyHelper) is compiled without this assembly.
// Compiled as the assembly URWPGSim2D.StrategyHelper (C# 3).
using System;
using URWPGSim2D.Common;
using URWPGSim2D.Core;
using xna = Microsoft.Xna.Framework;

namespace URWPGSim2D.StrategyHelper
{
    public static class Helpers
    {
        /// <summary>Drive the fish (and the ball it pushes) at destPtMm. decision: the fish's gears, set in
        /// place. angleTheta1/2 [deg]: below theta1 swim at VCode1 (farther than disThreshold [mm]) or VCode2,
        /// above theta2 turn slowly (VCode 1). cycles: the gear-switch time used by the overshoot guard. flag:
        /// true measures the distance from PositionMm, false from the head PolygonVertices[0].</summary>
        public static void Dribble(ref Decision decision, RoboFish fish, xna.Vector3 destPtMm, float destDirRad,
                                   float angleTheta1, float angleTheta2, float disThreshold, int VCode1, int VCode2,
                                   int cycles, int msPerCycle, bool flag)
        {
            float[] speeds = DataBasedOnExperiment.VCodeAndVelocityTable;
            float[] turns = DataBasedOnExperiment.TCodeAndAngularVelocityTable;
            double horizonSeconds = 15 * msPerCycle / 1000.0;
            double switchSeconds = cycles * msPerCycle / 1000.0;

            xna.Vector3 from = flag ? fish.PositionMm : fish.PolygonVertices[0];
            double distance = DistanceXZ(destPtMm, from);
            double aim = DirectionRad(destPtMm - fish.PositionMm);   // from the body centre whatever the flag
            if (distance < 30)
            {   // at the point: align with the wanted direction instead
                aim = destDirRad;
            }
            double error = Normalized(aim - fish.BodyDirectionRad);

            // Speed: the slowest gear (1..10) covering the distance while a full-rate turn closes the error.
            float fullTurnRate = (Math.Abs(turns[0]) + Math.Abs(turns[14])) / 2;
            double turnSeconds = Math.Abs((double)(error / fullTurnRate));
            int vcode = FirstGearReaching(speeds, 1, 10, distance / turnSeconds);
            if (Math.Abs(error) > angleTheta2 * Math.PI / 180.0)
            {
                vcode = 1;
            }
            else if (Math.Abs(error) < angleTheta1 * Math.PI / 180.0)
            {
                vcode = distance > disThreshold ? VCode1 : VCode2;
            }
            decision.VCode = vcode;

            // Turn: the gear nearest the rate closing the error in the (capped) time to swim the distance.
            double swimSeconds = distance / speeds[14];
            if (swimSeconds > horizonSeconds)
            {
                swimSeconds = horizonSeconds;
            }
            double rate = error / swimSeconds;
            double drift = fish.AngularVelocityRadPs * switchSeconds;
            int tcode;
            if (error <= 0)
            {
                tcode = TurnGearLeft(turns, rate);
                if (drift < error) tcode = 12;   // already turning left too fast: the opposite turn
            }
            else
            {
                tcode = TurnGearRight(turns, rate);
                if (drift > error) tcode = 2;
            }
            decision.TCode = tcode;
        }

        /// <summary>Steer the fish to the pose (destPtMm, destDirRad). Phase 1 heads for a point disThreshold
        /// [mm] behind the destination; phase 2 (times > 0 once started) stabilises the pose and counts times,
        /// which the caller resets. A heading error over angThreshold [deg] turns sharply (VCode 1, TCode 1 or
        /// 13) without touching times.</summary>
        public static void PoseToPose(ref Decision decision, RoboFish fish, xna.Vector3 destPtMm, float destDirRad,
                                      float angThreshold, float disThreshold, int msPerCycle, ref int times)
        {
            float[] speeds = DataBasedOnExperiment.VCodeAndVelocityTable;
            float[] turns = DataBasedOnExperiment.TCodeAndAngularVelocityTable;
            xna.Vector3 from = fish.PositionMm;
            double distance = DistanceXZ(destPtMm, from);
            xna.Vector3 behind = new xna.Vector3((float)(destPtMm.X - disThreshold * Math.Cos(destDirRad)), 0,
                                                 (float)(destPtMm.Z - disThreshold * Math.Sin(destDirRad)));
            bool far = DistanceXZ(behind, from) > 0.2 * disThreshold && times == 0;
            xna.Vector3 target = far ? behind : destPtMm;

            double error = Normalized(DirectionRad(target - fish.PositionMm) - fish.BodyDirectionRad);
            bool left = error <= 0;
            if (Math.Abs(error) > angThreshold * Math.PI / 180.0)
            {
                decision.VCode = 1;
                decision.TCode = left ? 1 : 13;
                return;
            }

            if (far)
            {   // phase 1: line-of-sight rate guidance at VCode 8, in float
                times = 0;
                float dx = target.X - from.X;
                float v = fish.VelocityMmPs;
                float sinT = (float)Math.Sin(fish.BodyDirectionRad);
                float cosT = (float)Math.Cos(fish.BodyDirectionRad);
                float squares = (float)Math.Pow(target.X - from.X, 2.0) + (float)Math.Pow(target.Z - from.Z, 2.0);
                float losRate = (dx * (v * sinT) - (-target.Z + from.Z) * (v * cosT)) / squares;
                double rate = 50 * losRate;
                decision.VCode = 8;
                decision.TCode = left ? TurnGearLeft(turns, rate) : TurnGearRight(turns, rate);
                return;
            }

            // phase 2: the pose stabiliser in the destination's frame
            times++;
            float headingError = destDirRad - fish.BodyDirectionRad;   // not normalised
            xna.Vector3 local = new xna.Vector3(0, 0, 0);
            UrwpgSimHelper.CoordinateTransformation(destDirRad, destPtMm, ref local, from);
            float u1 = -0.6f * local.X * (float)Math.Pow(Math.Sin(times * msPerCycle / 1000.0f), 2.0);
            float u2 = u1 * 12.0f * local.Z + u1 * 18.0f * (float)Math.Tan(headingError);
            double speed = u1 / Math.Cos(headingError);
            double turnRate = u2 * Math.Pow(Math.Cos(headingError), 2.0);
            if (distance < 150.0f && Math.Abs(error) < 10.0f * Math.PI / 180.0f)
            {
                decision.VCode = 0;
                decision.TCode = 7;
                return;
            }
            decision.VCode = FirstGearReaching(speeds, 2, 14, speed);
            decision.TCode = left ? TurnGearLeft(turns, turnRate) : TurnGearRight(turns, turnRate);
        }

        /// <summary>The direction of v (X, Z) in degrees in (-180, 180]; 0 for the zero vector.</summary>
        public static float GetAngleDegree(xna.Vector3 v)
        {
            float x = v.X;
            float z = v.Z;
            if (Math.Abs(x) < float.Epsilon)
            {   // on the Z axis: no arctangent
                if (Math.Abs(z) < float.Epsilon) return 0.0f;
                if (z > 0) return 90.0f;
                if (z < 0) return -90.0f;
                return 0.0f;
            }
            float deg = (float)(180 * Math.Atan(z / x) / Math.PI);
            if (x < 0)
            {
                return z >= 0 ? deg + 180.0f : deg - 180.0f;
            }
            return deg;
        }

        // sqrt of the squared float differences, summed in double
        static double DistanceXZ(xna.Vector3 a, xna.Vector3 b)
        {
            return Math.Sqrt(Math.Pow(a.X - b.X, 2.0) + Math.Pow(a.Z - b.Z, 2.0));
        }

        // the direction of v in radians: degrees from GetAngleDegree, converted as XNA does (float)
        static double DirectionRad(xna.Vector3 v)
        {
            return xna.MathHelper.ToRadians((float)GetAngleDegree(v));
        }

        // a difference of two angles in (-pi, pi] moved back into (-pi, pi] by one 2pi step
        static double Normalized(double delta)
        {
            if (delta > Math.PI) return delta - 2 * Math.PI;
            if (delta < -Math.PI) return delta + 2 * Math.PI;
            return delta;
        }

        // code = start; while (code < stop && table[code] < wanted) code++
        static int FirstGearReaching(float[] table, int start, int stop, double wanted)
        {
            int code = start;
            while (code < stop && table[code] < wanted)
            {
                code++;
            }
            return code;
        }

        // from straight (7) towards 0 while the gear still turns right of the wanted rate
        static int TurnGearLeft(float[] turns, double rate)
        {
            int code = 7;
            while (code > 0 && turns[code] > rate)
            {
                code--;
            }
            return code;
        }

        // from straight (7) towards 14 while the gear still turns left of the wanted rate
        static int TurnGearRight(float[] turns, double rate)
        {
            int code = 7;
            while (code < 14 && turns[code] < rate)
            {
                code++;
            }
            return code;
        }
    }
}
