// "bench pushers", a PoseToPose/Dribble user written for urwpg-jax in C# from the behaviour of its Python twin
// (urwpg_jax.commands.bench.PushersStrategy): fish 0 dribbles the ball at the middle of the opponent's goal
// line (Helpers.Dribble); fish j >= 1 swims to a point 150 + 120 j mm behind the ball on the line to that
// goal, 150 mm to alternate sides, facing the goal (Helpers.PoseToPose, one `times` counter per fish).
// Plays in urwpg-jax and, unmodified, in the original (with its StrategyHelper.dll).
using System;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;
using URWPGSim2D.StrategyHelper;
using xna = Microsoft.Xna.Framework;

namespace URWPGSim2D.Strategy
{
    public class Strategy : MarshalByRefObject, IStrategy
    {
        public override object InitializeLifetimeService()
        {
            return null;
        }

        private int[] times = null;

        public string GetTeamName()
        {
            return "bench pushers";
        }

        public Decision[] GetDecision(Mission mission, int teamId)
        {
            Team<RoboFish> team = mission.TeamsRef[teamId];
            Ball ball = mission.EnvRef.Balls[0];
            Field field = mission.EnvRef.FieldInfo;
            int ms = mission.CommonPara.MsPerCycle;
            int sign = team.Para.MyHalfCourt == HalfCourt.LEFT ? 1 : -1;
            xna.Vector3 goal = new xna.Vector3((float)(sign * field.FieldLengthXMm / 2.0), 0, 0);
            double bx = ball.PositionMm.X, bz = ball.PositionMm.Z;
            double toGoal = Math.Atan2((double)goal.Z - bz, (double)goal.X - bx);
            int n = team.Fishes.Count;
            if (times == null || times.Length != n)
            {
                times = new int[n];
            }
            Decision[] decisions = new Decision[n];
            for (int j = 0; j < n; j++)
            {
                RoboFish fish = team.Fishes[j];
                decisions[j].VCode = 0;
                decisions[j].TCode = 7;
                if (j == 0)
                {
                    Helpers.Dribble(ref decisions[j], fish, goal, (float)toGoal, 5, 10, 150, 6, 4, 15, ms, true);
                }
                else
                {
                    double back = 150.0 + 120.0 * j;
                    double across = (j % 2 * 2 - 1) * 150.0;
                    xna.Vector3 spot = new xna.Vector3(
                        (float)(bx - back * Math.Cos(toGoal) - across * Math.Sin(toGoal)), 0,
                        (float)(bz - back * Math.Sin(toGoal) + across * Math.Cos(toGoal)));
                    Helpers.PoseToPose(ref decisions[j], fish, spot, (float)toGoal, 30, 8 * ball.RadiusMm, ms, ref times[j]);
                }
            }
            return decisions;
        }
    }
}
