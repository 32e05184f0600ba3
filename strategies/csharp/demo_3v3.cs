// The official 3v3 demo ("水球3VS3 Test Team"), written for urwpg-jax in C# from the behaviour of its Python
// twin (strategies/demo_3v3.py, strategies/templates/strategy3v3.py): every fish stops (V0/T7) except fish 0,
// which swims fast turning right (V12/T8) while its team plays the LEFT half and slowly turning left (V3/T6)
// on the RIGHT half. Like the template, it computes a shooting point and the ball's edge point and never uses
// them. Plays in urwpg-jax and, unmodified, in the original.
using System;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;
using xna = Microsoft.Xna.Framework;

namespace URWPGSim2D.Strategy
{
    public class Strategy : MarshalByRefObject, IStrategy
    {
        public override object InitializeLifetimeService()
        {
            return null;
        }

        private Decision[] decisions = null;

        public string GetTeamName()
        {
            return "水球3VS3 Test Team";
        }

        public Decision[] GetDecision(Mission mission, int teamId)
        {
            if (decisions == null)
            {
                decisions = new Decision[mission.CommonPara.FishCntPerTeam];
            }
            Team<RoboFish> team = mission.TeamsRef[teamId];
            Ball ball = mission.EnvRef.Balls[0];
            Field field = mission.EnvRef.FieldInfo;
            int side = team.Para.MyHalfCourt == HalfCourt.LEFT ? 1 : -1;

            // the middle of the opponent's goal line, one ball radius inside, and the point behind the ball
            // on the line to it (the template's example computations; not used below)
            xna.Vector3 shootAt = new xna.Vector3(side * (field.FieldLengthXMm / 2 - field.ForbiddenZoneLengthXMm + ball.RadiusMm), 0, 0);
            float toShootRad = xna.MathHelper.ToRadians(AngleDegrees(shootAt - ball.PositionMm));
            xna.Vector3 behindBall = new xna.Vector3((float)(ball.PositionMm.X - ball.RadiusMm * Math.Cos(toShootRad)), 0,
                                                     (float)(ball.PositionMm.Z - ball.RadiusMm * Math.Sin(toShootRad)));

            for (int i = 0; i < mission.CommonPara.FishCntPerTeam; i++)
            {
                decisions[i].VCode = 0;
                decisions[i].TCode = 7;
            }
            if (team.Para.MyHalfCourt == HalfCourt.LEFT)
            {
                decisions[0].VCode = 12;
                decisions[0].TCode = 8;
            }
            else
            {
                decisions[0].VCode = 3;
                decisions[0].TCode = 6;
            }
            return decisions;
        }

        // direction of v (X, Z) in degrees in (-180, 180], 0 for the zero vector
        static float AngleDegrees(xna.Vector3 v)
        {
            if (Math.Abs(v.X) < float.Epsilon)
            {
                return v.Z > 0 ? 90.0f : (v.Z < 0 ? -90.0f : 0.0f);
            }
            float deg = (float)(180 * Math.Atan(v.Z / v.X) / Math.PI);
            if (v.X < 0)
            {
                return v.Z >= 0 ? deg + 180.0f : deg - 180.0f;
            }
            return deg;
        }
    }
}
