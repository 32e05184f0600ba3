// The official 1v1 demo ("水球1VS1 Test Team"), written for urwpg-jax in C# from the behaviour of its Python
// twin (strategies/demo_1v1.py, strategies/templates/strategy1v1.py): every fish, every cycle, V1/T8 (slow,
// turning gently right). Plays in urwpg-jax and, unmodified, in the original.
using System;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;

namespace URWPGSim2D.Strategy
{
    public class Strategy : MarshalByRefObject, IStrategy
    {
        // the remoting lease of the original's loader: never expire
        public override object InitializeLifetimeService()
        {
            return null;
        }

        private Decision[] decisions = null;

        public string GetTeamName()
        {
            return "水球1VS1 Test Team";
        }

        public Decision[] GetDecision(Mission mission, int teamId)
        {
            if (decisions == null)
            {
                decisions = new Decision[mission.CommonPara.FishCntPerTeam];
            }
            for (int i = 0; i < mission.CommonPara.FishCntPerTeam; i++)
            {
                decisions[i].VCode = 1;
                decisions[i].TCode = 8;
            }
            return decisions;
        }
    }
}
