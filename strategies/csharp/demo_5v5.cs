// The official 5v5 demo ("水球5VS5 Test Team 1"), written for urwpg-jax in C# from the behaviour of its Python
// twin (strategies/demo_5v5.py, strategies/templates/strategy5v5.py): it returns its freshly allocated decision
// array, whose entries keep the struct default V0/T0 (every fish still, sharpest left turn requested).
using System;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;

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
            return "水球5VS5 Test Team 1";
        }

        public Decision[] GetDecision(Mission mission, int teamId)
        {
            if (decisions == null)
            {
                decisions = new Decision[mission.CommonPara.FishCntPerTeam];
            }
            return decisions;
        }
    }
}
