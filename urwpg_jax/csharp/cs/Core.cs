// urwpg-jax C# facade: URWPGSim2D.Core, the experiment tables strategies read (spec 2.2).
//
// Written for urwpg-jax; the values are those recorded from the shipped Core (tests/golden/tables.json).
// Only DataBasedOnExperiment is provided: the rest of Core (locomotion, collision response, noise) runs on the
// simulator's side, never inside a strategy. Compiled as the assembly URWPGSim2D.Core (C# 3).
namespace URWPGSim2D.Core
{
    /// <summary>The gear tables (static, writable fields, as in the shipped Core; per process, so per team).</summary>
    public static class DataBasedOnExperiment
    {
        /// <summary>Steady speed [mm/s] of VCode 0..15 (not monotone: VCode 13 is slower than 12).</summary>
        public static float[] VCodeAndVelocityTable = new float[]
        {
            0f, 10f, 35f, 67f, 98f, 112f, 135f, 154f, 175f, 227f, 273f, 291f, 298f, 294f, 307f, 317f
        };

        /// <summary>Steady turn rate [rad/s] of TCode 0..15 (7 straight, negative = left).</summary>
        public static float[] TCodeAndAngularVelocityTable = new float[]
        {
            -0.394f, -0.297f, -0.244f, -0.192f, -0.137f, -0.087f, -0.052f, 0f,
            0.052f, 0.087f, 0.137f, 0.192f, 0.244f, 0.297f, 0.349f, 0.349f
        };

        /// <summary>Cycles of a VCode change from row code to column code (10 off the diagonal, 0 on it).</summary>
        public static int[,] VCodeSwitchCycleCntTable = SwitchTable();

        /// <summary>Cycles of a TCode change (10 off the diagonal, 0 on it).</summary>
        public static int[,] TCodeSwitchCycleCntTable = SwitchTable();

        /// <summary>Ball deceleration [mm/s^2] by speed band (spec 3).</summary>
        public static float[] BallAccelerationTable = new float[] { -250f, -100f, -25f, -6.25f };

        static int[,] SwitchTable()
        {
            int[,] t = new int[16, 16];
            for (int i = 0; i < 16; i++)
            {
                for (int j = 0; j < 16; j++)
                {
                    t[i, j] = i == j ? 0 : 10;
                }
            }
            return t;
        }
    }
}
