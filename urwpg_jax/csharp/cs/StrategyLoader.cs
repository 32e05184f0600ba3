// urwpg-jax C# facade: URWPGSim2D.StrategyLoader, the interface a team's strategy implements (spec 8).
// Written for urwpg-jax. Compiled as the assembly URWPGSim2D.StrategyLoader (C# 3).
using URWPGSim2D.Common;

namespace URWPGSim2D.StrategyLoader
{
    /// <summary>What the class URWPGSim2D.Strategy.Strategy implements. One instance per team, for the whole
    /// match; GetDecision is called once per cycle and returns one Decision per fish of TeamsRef[teamId].</summary>
    public interface IStrategy
    {
        string GetTeamName();

        Decision[] GetDecision(Mission mission, int teamId);
    }
}
