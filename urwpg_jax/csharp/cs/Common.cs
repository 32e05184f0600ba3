// urwpg-jax C# facade: URWPGSim2D.Common, the object model a strategy reads (the Mission it is handed).
//
// Written for urwpg-jax from the behaviour of URWPGSim2D's Common.dll (spec 8, docs/csharp.md): the same
// namespaces, type names, member names and member kinds (public fields stay fields, Field's sizes stay
// auto-properties), so that a team's strategy compiles unchanged. Only what a strategy can use is here: the
// simulation itself (locomotion, collisions, drawing, rules) runs in urwpg-jax, not in the strategy process.
// The Mission a strategy receives is built by the host (urwpg-strategy-host) from the simulator's message each
// cycle: a fresh object per call, as the original's Mission.Clone() sent across an AppDomain.
// Compiled as the assembly URWPGSim2D.Common (C# 3). URWPG_DRAWING (defined when System.Drawing is available)
// adds the System.Drawing members (colours, trajectory points); they keep their default values here.
using System;
using System.Collections;
using System.Collections.Generic;
#if URWPG_DRAWING
using System.Drawing;
#endif
using xna = Microsoft.Xna.Framework;

[assembly: System.Runtime.CompilerServices.InternalsVisibleTo("urwpg-strategy-host")]

namespace URWPGSim2D.Common
{
    /// <summary>One fish's gears. VCode 0..15 (0 stops), TCode 0..15 (0 sharpest left, 7 straight). A struct:
    /// new Decision[n] holds V0/T0 entries.</summary>
    [Serializable]
    public struct Decision
    {
        public int VCode;
        public int TCode;
    }

    [Serializable]
    public enum HalfCourt
    {
        LEFT = 0,
        RIGHT
    }

    [Serializable]
    public enum CollisionType
    {
        NONE = 0,
        FISH_FISH,
        FISH_BALL,
        FISH_POOL,
        FISH_OBSTACLE,
        FISH_CHANNEL,
        BALL_POOL,
        BALL_OBSTACLE,
        BALL_CHANNEL
    }

    /// <summary>A robotic fish (pose, motion, shape and collision polygons). Geometry defaults are the shipped
    /// config.xml's (body 160 x 45, head 30, tail joints 88/66/55).</summary>
    [Serializable]
    public class RoboFish : ICloneable
    {
        public Hashtable HtFishVariables = new Hashtable();

        public int HeadLength;
        public int BodyLength;
        public int BodyWidth;
        public int TailJointLength1;
        public int TailJointLength2;
        public int TailJointLength3;
        public float TailToBodyAngle1;
        public float TailToBodyAngle2;
        public float TailToBodyAngle3;
        public float InitPhase;

        public xna.Vector3 PositionMm;
        public xna.Vector3 PrePositionMm;
        public float BodyDirectionRad;
        public float PreBodyDirectionRad;
        public float VelocityMmPs;
        public float PreVelocityMmPs;
        public float VelocityDirectionRad;
        public float PreVelocityDirectionRad;
        public float AngularVelocityRadPs;
        public float PreAngularVelocityRadPs;

        public Decision Tactic;
        public Decision PreTactic;
        public Decision TargetTactic;

        public xna.Vector3 CollisionModelCenterPositionMm;
        public int CollisionModelRadiusMm;
        public List<xna.Vector3> PolygonVertices = new List<xna.Vector3>(7);
        public xna.Vector3 CollisionModelBodyCenterPositionMm;
        public int CollisionModelBodyRadiusMm;
        public xna.Vector3 CollisionModelTailCenterPositionMm;
        public int CollisionModelTailRadiusMm;
        public List<xna.Vector3> LeftPectoralPolygonVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> RightPectoralPolygonVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> BodyPolygonVertices = new List<xna.Vector3>(5);
        public List<xna.Vector3> Tail1PolygonVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> Tail2PolygonVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> Tail3PolygonVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> LeftCaudalFinVertices = new List<xna.Vector3>(3);
        public List<xna.Vector3> RightCaudalFinVertices = new List<xna.Vector3>(3);
        public List<float> TransactionVectorThreshold = new List<float>(4);
        public List<xna.Vector3> PrePolygonVertices = new List<xna.Vector3>(7);
        public List<CollisionType> Collision = new List<CollisionType>();
#if URWPG_DRAWING
        public Color ColorFish;
        public Color ColorId;
#endif
        public int CountDrawing;
#if URWPG_DRAWING
        public List<Point> TrajectoryPoints = new List<Point>();
#endif
        public int FishBodyRadiusMm;

        public RoboFish()
        {
            SetFish();
            Fill(PolygonVertices, 7);
            Fill(PrePolygonVertices, 7);
            Fill(BodyPolygonVertices, 5);
            Fill(LeftPectoralPolygonVertices, 4);
            Fill(RightPectoralPolygonVertices, 4);
            Fill(Tail1PolygonVertices, 4);
            Fill(Tail2PolygonVertices, 4);
            Fill(Tail3PolygonVertices, 4);
            Fill(LeftCaudalFinVertices, 3);
            Fill(RightCaudalFinVertices, 3);
            for (int i = 0; i < 4; i++)
            {
                TransactionVectorThreshold.Add(0f);
            }
            Tactic.TCode = 7;
            PreTactic.TCode = 7;
            TargetTactic.TCode = 7;
        }

        static void Fill(List<xna.Vector3> list, int n)
        {
            for (int i = 0; i < n; i++)
            {
                list.Add(new xna.Vector3());
            }
        }

        /// <summary>The shape from the shipped config.xml, and the bounding-circle radii derived from it.</summary>
        public void SetFish()
        {
            HeadLength = 30;
            BodyLength = 160;
            BodyWidth = 45;
            TailJointLength1 = 88;
            TailJointLength2 = 66;
            TailJointLength3 = 55;
            CollisionModelRadiusMm = (BodyLength + TailJointLength1 + TailJointLength2 + TailJointLength3) / 2;
            CollisionModelBodyRadiusMm = BodyLength / 2;
            CollisionModelTailRadiusMm = (TailJointLength1 + TailJointLength2 + TailJointLength3) / 2;
            FishBodyRadiusMm = (int)Math.Sqrt(BodyLength * BodyLength + BodyWidth * BodyWidth) / 2;
        }

        /// <summary>A copy as the original's RoboFish.Clone makes it: pose, speeds, collision model, tail angles,
        /// vertex lists and HtFishVariables; Tactic/TargetTactic and the Pre* members keep their defaults.</summary>
        public virtual object Clone()
        {
            RoboFish t = new RoboFish();
            t.PositionMm = PositionMm;
            t.BodyDirectionRad = BodyDirectionRad;
            t.VelocityMmPs = VelocityMmPs;
            t.VelocityDirectionRad = VelocityDirectionRad;
            t.AngularVelocityRadPs = AngularVelocityRadPs;
            t.CollisionModelRadiusMm = CollisionModelRadiusMm;
            t.CollisionModelBodyRadiusMm = CollisionModelBodyRadiusMm;
            t.CollisionModelTailRadiusMm = CollisionModelTailRadiusMm;
            t.BodyWidth = BodyWidth;
            t.BodyLength = BodyLength;
            t.CollisionModelCenterPositionMm = CollisionModelCenterPositionMm;
            t.CollisionModelBodyCenterPositionMm = CollisionModelBodyCenterPositionMm;
            t.CollisionModelTailCenterPositionMm = CollisionModelTailCenterPositionMm;
            t.TailToBodyAngle1 = TailToBodyAngle1;
            t.TailToBodyAngle2 = TailToBodyAngle2;
            t.TailToBodyAngle3 = TailToBodyAngle3;
            CopyInto(PolygonVertices, t.PolygonVertices);
            CopyInto(BodyPolygonVertices, t.BodyPolygonVertices);
            CopyInto(Tail1PolygonVertices, t.Tail1PolygonVertices);
            CopyInto(Tail2PolygonVertices, t.Tail2PolygonVertices);
            CopyInto(Tail3PolygonVertices, t.Tail3PolygonVertices);
            CopyInto(LeftPectoralPolygonVertices, t.LeftPectoralPolygonVertices);
            CopyInto(RightPectoralPolygonVertices, t.RightPectoralPolygonVertices);
            CopyInto(LeftCaudalFinVertices, t.LeftCaudalFinVertices);
            CopyInto(RightCaudalFinVertices, t.RightCaudalFinVertices);
            foreach (DictionaryEntry e in HtFishVariables)
            {
                t.HtFishVariables.Add(e.Key, e.Value);
            }
            return t;
        }

        static void CopyInto(List<xna.Vector3> from, List<xna.Vector3> to)
        {
            for (int i = 0; i < to.Count && i < from.Count; i++)
            {
                to[i] = from[i];
            }
        }
    }

    /// <summary>A team: its common parameters and its fish (Team&lt;RoboFish&gt; in a Mission).</summary>
    [Serializable]
    public class Team<TFish>
    {
        public TeamCommonPara Para = new TeamCommonPara();
        public List<TFish> Fishes = new List<TFish>();

        public Team()
        {
            Para.MyHalfCourt = HalfCourt.LEFT;
        }
    }

    [Serializable]
    public class TeamCommonPara : ICloneable
    {
        public int FishCount;
        public HalfCourt MyHalfCourt;
        public int Score;
        public string Name;
        public bool IsReady;

        public virtual object Clone()
        {
            TeamCommonPara t = new TeamCommonPara();
            t.FishCount = FishCount;
            t.MyHalfCourt = MyHalfCourt;
            t.Score = Score;
            t.Name = Name;
            return t;
        }
    }

    [Serializable]
    public class MissionCommonPara : ICloneable
    {
        public string Name;
        public int TeamCount;
        public int FishCntPerTeam;
        public int TotalSeconds;
        public int MsPerCycle;
        public int RemainingCycles;
        public bool IsRunning;
        public bool IsPaused;
        public bool IsShowDlgNeeded;
        public string Message;
        public int DisplayingCycles;
        public bool IsPauseNeeded;
        public bool IsExchangedHalfCourt;
        public bool IsGoalBlockNeeded;
        public int IsFieldInnerLinesNeeded;

        public MissionCommonPara() { }

        public MissionCommonPara(string strName, int iTeamCount, int iFishCntPerTeam, int iTotalSeconds,
                                 int iMsPerCycle, bool isGoalBlockNeeded, bool isFieldInnerLinesNeeded)
            : this(strName, iTeamCount, iFishCntPerTeam, iTotalSeconds, iMsPerCycle, isGoalBlockNeeded,
                   isFieldInnerLinesNeeded ? 1 : 0)
        {
        }

        public MissionCommonPara(string strName, int iTeamCount, int iFishCntPerTeam, int iTotalSeconds,
                                 int iMsPerCycle, bool isGoalBlockNeeded, int isFieldInnerLinesNeeded)
        {
            Name = strName;
            TeamCount = iTeamCount;
            FishCntPerTeam = iFishCntPerTeam;
            TotalSeconds = iTotalSeconds;
            MsPerCycle = iMsPerCycle;
            IsGoalBlockNeeded = isGoalBlockNeeded;
            IsFieldInnerLinesNeeded = isFieldInnerLinesNeeded;
            RemainingCycles = TotalSeconds * 1000 / MsPerCycle;
        }

        /// <summary>A copy as the original's Clone makes it: Name, TeamCount, FishCntPerTeam, TotalSeconds,
        /// MsPerCycle, RemainingCycles, IsRunning and IsExchangedHalfCourt only.</summary>
        public virtual object Clone()
        {
            MissionCommonPara t = new MissionCommonPara();
            t.FishCntPerTeam = FishCntPerTeam;
            t.IsRunning = IsRunning;
            t.MsPerCycle = MsPerCycle;
            t.Name = Name;
            t.RemainingCycles = RemainingCycles;
            t.TeamCount = TeamCount;
            t.TotalSeconds = TotalSeconds;
            t.IsExchangedHalfCourt = IsExchangedHalfCourt;
            return t;
        }
    }

    /// <summary>The mission handed to GetDecision (a plain Mission, never a mission subclass).</summary>
    [Serializable]
    public class Mission : ICloneable
    {
        public MissionCommonPara CommonPara = new MissionCommonPara();
        public List<Team<RoboFish>> TeamsRef = new List<Team<RoboFish>>();
        public SimEnvironment EnvRef = new SimEnvironment();
        /// <summary>The server's decision array: null in the mission a strategy receives.</summary>
        public Decision[,] DecisionRef;
        /// <summary>Mission variables (string keys and values, e.g. "CompetitionPeriod").</summary>
        public Hashtable HtMissionVariables = new Hashtable();

        public Mission()
        {
            CommonPara.Name = "1 Versus 1";
            CommonPara.TeamCount = 2;
            CommonPara.FishCntPerTeam = 1;
            CommonPara.TotalSeconds = 10 * 60;
            CommonPara.MsPerCycle = 100;
            CommonPara.RemainingCycles = CommonPara.TotalSeconds * 1000 / CommonPara.MsPerCycle;
        }

        public MissionCommonPara GetMissionCommonPara() { return CommonPara; }
        public List<Team<RoboFish>> GetTeams() { return TeamsRef; }
        public SimEnvironment GetEnvironment() { return EnvRef; }
        public Decision[,] GetDecision() { return DecisionRef; }

        /// <summary>A deep copy as the original's Mission.Clone makes it (see the members' Clone methods).</summary>
        public virtual object Clone()
        {
            Mission t = new Mission();
            t.CommonPara = (MissionCommonPara)CommonPara.Clone();
            foreach (Team<RoboFish> team in TeamsRef)
            {
                Team<RoboFish> nt = new Team<RoboFish>();
                nt.Para = (TeamCommonPara)team.Para.Clone();
                foreach (RoboFish f in team.Fishes)
                {
                    nt.Fishes.Add((RoboFish)f.Clone());
                }
                t.TeamsRef.Add(nt);
            }
            t.EnvRef = (SimEnvironment)EnvRef.Clone();
            foreach (DictionaryEntry e in HtMissionVariables)
            {
                t.HtMissionVariables.Add(e.Key, e.Value);
            }
            return t;
        }
    }

    /// <summary>The environment: field, balls, obstacles, channels.</summary>
    [Serializable]
    public class SimEnvironment : ICloneable
    {
        public Field FieldInfo = Field.Instance();
        public List<Ball> Balls = new List<Ball>();
        public List<RoundedObstacle> ObstaclesRound = new List<RoundedObstacle>();
        public List<RectangularObstacle> ObstaclesRect = new List<RectangularObstacle>();
        public List<RectangularDynamic> DynamicRect = new List<RectangularDynamic>();
        public List<Channel> Channels = new List<Channel>();
        public Hashtable HtEnvVariables = new Hashtable();

        /// <summary>A copy as the original makes it: FieldInfo is this process's Field.Instance(), the lists
        /// hold copies made by the elements' Clone.</summary>
        public virtual object Clone()
        {
            SimEnvironment t = new SimEnvironment();
            foreach (Ball b in Balls) t.Balls.Add((Ball)b.Clone());
            foreach (RoundedObstacle o in ObstaclesRound) t.ObstaclesRound.Add((RoundedObstacle)o.Clone());
            foreach (RectangularObstacle o in ObstaclesRect) t.ObstaclesRect.Add((RectangularObstacle)o.Clone());
            foreach (RectangularDynamic o in DynamicRect) t.DynamicRect.Add((RectangularDynamic)o.Clone());
            foreach (Channel c in Channels) t.Channels.Add((Channel)c.Clone());
            foreach (DictionaryEntry e in HtEnvVariables)
            {
                t.HtEnvVariables.Add(e.Key, e.Value);
            }
            return t;
        }
    }

    /// <summary>The pool. Field.Instance() is this process's own field as the original builds it in a
    /// strategy's AppDomain: the shipped config.xml's sizes (3000 x 2000 mm, whatever the mission; the
    /// mission's own field is EnvRef.FieldInfo) on a 1920 x 1080 screen, with zero goal-block vertices.</summary>
    [Serializable]
    public class Field : ICloneable
    {
        static Field instance;

        public static Field Instance()
        {
            lock (typeof(Field))
            {
                if (instance == null)
                {
                    instance = new Field();
                }
                return instance;
            }
        }

        internal Field()
        {
            SetField();
            for (int i = 0; i < 4; i++)
            {
                BorderLeftTopVertices.Add(new xna.Vector3());
                BorderLeftBottomVertices.Add(new xna.Vector3());
                BorderRightTopVertices.Add(new xna.Vector3());
                BorderRightBottomVertices.Add(new xna.Vector3());
            }
        }

        public double ScaleMmToPix { get; set; }
        public double ScaleMmToPixX { get; set; }
        public double ScaleMmToPixZ { get; set; }
        public int FieldCenterXPix { get; set; }
        public int FieldCenterZPix { get; set; }
        public int TabControlLengthXPix { get; set; }
        public int TabControlLengthZPix { get; set; }
        public int FieldInnerBorderPix { get; set; }
        public int FieldOuterBorderPix { get; set; }
        public int SpanBetweenFieldAndTabControlPix { get; set; }
        public int FormPaddingPix { get; set; }
        public int PictureBoxXPix { get; set; }
        public int PictureBoxZPix { get; set; }
        public int FormLengthXPix { get; set; }
        public int FormLengthZPix { get; set; }
        public int FieldLengthXPix { get; set; }
        public int FieldLengthZPix { get; set; }
        public int GoalWidthPix { get; set; }
        public int GoalDepthPix { get; set; }
        public int GoalBlockWidthPix { get; set; }
        public int GoalBlockDepthPix { get; set; }
        public int ForbiddenZoneLengthZPix { get; set; }
        public int ForbiddenZoneLengthXPix { get; set; }
        public int CenterCircleRadiusPix { get; set; }
        public int MovingCircleRadiusPix { get; set; }
        public int OffsetHeightPix { get; set; }
        public int OffsetWidthPix { get; set; }

        public int FieldLengthXMm { get; set; }
        public int FieldLengthZMm { get; set; }
        public int FieldLengthXOriMm { get; set; }
        public int FieldLengthZOriMm { get; set; }
        public int GoalWidthMm { get; set; }
        public int GoalDepthMm { get; set; }
        public int ForbiddenZoneLengthZMm { get; set; }
        public int ForbiddenZoneLengthXMm { get; set; }
        public int CenterCircleRadiusMm { get; set; }
        public int OffsetHeightMm { get; set; }
        public int OffsetWidthMm { get; set; }
        public int MovingCircleRadiusMm { get; set; }
        public int LeftMm { get; set; }
        public int TopMm { get; set; }
        public int RightMm { get; set; }
        public int BottomMm { get; set; }

        public List<xna.Vector3> BorderLeftTopVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> BorderLeftBottomVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> BorderRightTopVertices = new List<xna.Vector3>(4);
        public List<xna.Vector3> BorderRightBottomVertices = new List<xna.Vector3>(4);
        public bool IsGoalBlockRegular = true;

        /// <summary>The shipped config.xml's values (its missing OffsetWidthMm ends the original's reading
        /// early, so MovingCircleRadiusMm keeps 80), then FieldCalculation.</summary>
        public void SetField()
        {
            TabControlLengthXPix = 312;
            TabControlLengthZPix = 550;
            FieldInnerBorderPix = 5;
            FieldOuterBorderPix = 20;
            SpanBetweenFieldAndTabControlPix = 10;
            FormPaddingPix = 10;
            FieldLengthXMm = 3000;
            FieldLengthZMm = 2000;
            GoalDepthMm = 150;
            GoalWidthMm = 400;
            MovingCircleRadiusMm = 80;
            ForbiddenZoneLengthXMm = 400;
            ForbiddenZoneLengthZMm = 1000;
            CenterCircleRadiusMm = 500;
            OffsetHeightMm = 1200;
            OffsetWidthMm = 1900;
            FieldLengthXOriMm = FieldLengthXMm;
            FieldLengthZOriMm = FieldLengthZMm;
            FieldCalculation();
        }

        /// <summary>The pixel sizes and the mm bounds from the mm sizes, for a 1920-pixel-wide screen (the
        /// original reads the screen; 1920 x 1080 gives the 4 mm/px of the recorded traces).</summary>
        public void FieldCalculation()
        {
            const int screenWidth = 1920;
            double boxRatio = (double)(screenWidth - TabControlLengthXPix - 2 * FormPaddingPix
                                       - SpanBetweenFieldAndTabControlPix - 10) / (double)TabControlLengthZPix;
            double fieldRatio = (double)FieldLengthXMm / (double)FieldLengthZMm;
            int borders = 2 * FieldInnerBorderPix + 2 * FieldOuterBorderPix;
            if (fieldRatio <= boxRatio)
            {   // the height limits the drawing
                FieldLengthZPix = TabControlLengthZPix - borders;
                ScaleMmToPix = (double)FieldLengthZMm / (double)FieldLengthZPix;
                FieldLengthXPix = Pix(FieldLengthXMm);
            }
            else
            {   // the width limits it
                PictureBoxXPix = screenWidth - TabControlLengthXPix - 2 * FormPaddingPix - SpanBetweenFieldAndTabControlPix - 10;
                FieldLengthXPix = PictureBoxXPix - borders;
                ScaleMmToPix = (double)FieldLengthXMm / (double)FieldLengthXPix;
                FieldLengthZPix = Pix(FieldLengthZMm);
            }
            GoalDepthPix = Pix(GoalDepthMm);
            GoalWidthPix = Pix(GoalWidthMm);
            GoalBlockWidthPix = (int)((FieldLengthZPix - GoalWidthPix) / 2 + 0.5);
            GoalBlockDepthPix = GoalDepthPix;
            PictureBoxXPix = FieldLengthXPix + borders;
            PictureBoxZPix = FieldLengthZPix + borders;
            FormLengthXPix = TabControlLengthXPix + FieldLengthXPix + SpanBetweenFieldAndTabControlPix + borders + 2 * FormPaddingPix;
            FormLengthZPix = TabControlLengthZPix + 2 * FormPaddingPix;
            ForbiddenZoneLengthXPix = Pix(ForbiddenZoneLengthXMm);
            ForbiddenZoneLengthZPix = Pix(ForbiddenZoneLengthZMm);
            CenterCircleRadiusPix = Pix(CenterCircleRadiusMm);
            MovingCircleRadiusPix = Pix(MovingCircleRadiusMm);
            OffsetHeightPix = Pix(OffsetHeightMm);
            OffsetWidthPix = Pix(OffsetWidthMm);
            ScaleMmToPixX = ScaleMmToPix;
            ScaleMmToPixZ = ScaleMmToPix;
            LeftMm = -FieldLengthXMm / 2;
            RightMm = FieldLengthXMm / 2;
            TopMm = -FieldLengthZMm / 2;
            BottomMm = FieldLengthZMm / 2;
            FieldCenterXPix = FieldOuterBorderPix + FieldInnerBorderPix + FieldLengthXPix / 2;
            FieldCenterZPix = FieldOuterBorderPix + FieldInnerBorderPix + FieldLengthZPix / 2;
        }

        int Pix(int mm) { return (int)(mm / ScaleMmToPix + 0.5); }

        public int MmToPixX(int mm) { return (int)(mm / ScaleMmToPixX + 0.5) + FieldCenterXPix; }
        public int MmToPixZ(int mm) { return (int)(mm / ScaleMmToPixZ + 0.5) + FieldCenterZPix; }

        public xna.Vector3 MmToPix(xna.Vector3 vector3)
        {
            return new xna.Vector3(MmToPixX((int)vector3.X), 0, MmToPixZ((int)vector3.Z));
        }

        public xna.Vector3 PixToMm(xna.Vector3 vector3Pix)
        {
            return new xna.Vector3((float)((vector3Pix.X - FieldCenterXPix) * ScaleMmToPixX), 0,
                                   (float)((vector3Pix.Z - FieldCenterZPix) * ScaleMmToPixZ));
        }

#if URWPG_DRAWING
        public Point MmToPix(Point pointMm) { return new Point(MmToPixX(pointMm.X), MmToPixZ(pointMm.Y)); }

        public Point PixToMm(Point pointPix)
        {
            return new Point((int)((pointPix.X - FieldCenterXPix) * ScaleMmToPixX),
                             (int)((pointPix.Y - FieldCenterZPix) * ScaleMmToPixZ));
        }
#endif

        /// <summary>The field itself (the original's Field.Clone returns this).</summary>
        public virtual object Clone() { return this; }
    }

    [Serializable]
    public class RoundedDynamic : ICloneable
    {
        public int RadiusMm;
#if URWPG_DRAWING
        public Color ColorFilled;
        public Color ColorBorder;
#endif
        public int BorderWidthPix;
        public xna.Vector3 PositionMm;
        public xna.Vector3 PrePositionMm;
        public float VelocityMmPs;
        public float PreVelocityMmPs;
        public float VelocityDirectionRad;
        public float PreVelocityDirectionRad;
        public float AngularVelocityRadPs;
        public float PreAngularVelocityRadPs;
        public CollisionType Collision;
        public CollisionType PreCollision;

        public RoundedDynamic() { SetRoundedDynamic(); }

        public void SetRoundedDynamic()
        {
            RadiusMm = 58;
            BorderWidthPix = 0;
        }

        protected void CopyMotionTo(RoundedDynamic t)
        {
            t.RadiusMm = RadiusMm;
            t.BorderWidthPix = BorderWidthPix;
            t.PositionMm = PositionMm;
            t.VelocityMmPs = VelocityMmPs;
            t.VelocityDirectionRad = VelocityDirectionRad;
            t.AngularVelocityRadPs = AngularVelocityRadPs;
        }

        /// <summary>Radius, border, position, speed, direction and turn rate (as the original copies).</summary>
        public virtual object Clone()
        {
            RoundedDynamic t = new RoundedDynamic();
            CopyMotionTo(t);
            return t;
        }
    }

    [Serializable]
    public class RoundedStatic : ICloneable
    {
        public int RadiusMm;
#if URWPG_DRAWING
        public Color ColorFilled;
        public Color ColorBorder;
#endif
        public int BorderWidthPix;
        public xna.Vector3 PositionMm;

        public RoundedStatic() { SetRoundedStatic(); }

        public void SetRoundedStatic()
        {
            RadiusMm = 58;
            BorderWidthPix = 0;
        }

        protected void CopyShapeTo(RoundedStatic t)
        {
            t.RadiusMm = RadiusMm;
            t.BorderWidthPix = BorderWidthPix;
            t.PositionMm = PositionMm;
        }

        public virtual object Clone()
        {
            RoundedStatic t = new RoundedStatic();
            CopyShapeTo(t);
            return t;
        }
    }

    [Serializable]
    public class RectangularStatic : ICloneable
    {
        public int LengthMm;
        public int WidthMm;
        public float DirectionRad;
#if URWPG_DRAWING
        public Color ColorFilled;
        public Color ColorBorder;
#endif
        public int BorderWidthPix;
        public xna.Vector3 PositionMm;
        public float LengthDirectionRad;
        public int CircumcircleRadiusMm;
        public List<xna.Vector3> PolygonVertices = new List<xna.Vector3>(4);

        public RectangularStatic() { SetRectangularStatic(); }

        public void SetRectangularStatic()
        {
            LengthMm = 100;
            WidthMm = 100;
            DirectionRad = 0;
            BorderWidthPix = 0;
            for (int i = 0; i < 4; i++)
            {
                PolygonVertices.Add(new xna.Vector3(0, 0, 0));
            }
        }

        /// <summary>The circumcircle radius and the four corners from the centre, sizes and direction.</summary>
        public void CalculateCollisionDetectionParas()
        {
            CircumcircleRadiusMm = (int)Math.Sqrt(LengthMm * LengthMm + WidthMm * WidthMm) / 2;
            float s = (float)Math.Sin(DirectionRad);
            float c = (float)Math.Cos(DirectionRad);
            float x = PositionMm.X, z = PositionMm.Z;
            PolygonVertices[0] = new xna.Vector3(x - LengthMm * c / 2 + WidthMm * s / 2, 0, z - LengthMm * s / 2 - WidthMm * c / 2);
            PolygonVertices[1] = new xna.Vector3(x + LengthMm * c / 2 + WidthMm * s / 2, 0, z + LengthMm * s / 2 - WidthMm * c / 2);
            PolygonVertices[2] = new xna.Vector3(x + LengthMm * c / 2 - WidthMm * s / 2, 0, z + LengthMm * s / 2 + WidthMm * c / 2);
            PolygonVertices[3] = new xna.Vector3(x - LengthMm * c / 2 - WidthMm * s / 2, 0, z - LengthMm * s / 2 + WidthMm * c / 2);
        }

        protected void CopyShapeTo(RectangularStatic t)
        {
            t.BorderWidthPix = BorderWidthPix;
            t.WidthMm = WidthMm;
            t.LengthMm = LengthMm;
            t.LengthDirectionRad = LengthDirectionRad;
            t.DirectionRad = DirectionRad;
            t.PositionMm = PositionMm;
        }

        /// <summary>Sizes, directions and position (as the original copies: not the corners).</summary>
        public virtual object Clone()
        {
            RectangularStatic t = new RectangularStatic();
            CopyShapeTo(t);
            return t;
        }
    }

    [Serializable]
    public class RectangularDynamic : ICloneable
    {
        public string Name;
        public bool IsDeletionAllowed;
        public int LengthMm;
        public int WidthMm;
        public float DirectionRad;
#if URWPG_DRAWING
        public Color ColorFilled;
        public Color ColorBorder;
#endif
        public int BorderWidthPix;
        public xna.Vector3 PositionMm;
        public xna.Vector3 PrePositionMm;
        public float LengthDirectionRad;
        public float PreLengthDirectionRad;
        public float VelocityMmPs;
        public float PreVelocityMmPs;
        public float VelocityDirectionRad;
        public float PreVelocityDirectionRad;
        public float AngularVelocityRadPs;
        public float PreAngularVelocityRadPs;
        public int CircleTimes;
        public int TimesCouter;
        public CollisionType Collision;
        public CollisionType PreCollision;
        public int CircumcircleRadiusMm;
        public List<xna.Vector3> PolygonVertices = new List<xna.Vector3>(4);

        public RectangularDynamic()
        {
            LengthMm = 100;
            WidthMm = 100;
            for (int i = 0; i < 4; i++)
            {
                PolygonVertices.Add(new xna.Vector3(0, 0, 0));
            }
        }

        public virtual object Clone()
        {
            RectangularDynamic t = new RectangularDynamic();
            t.Name = Name;
            t.IsDeletionAllowed = IsDeletionAllowed;
            t.LengthMm = LengthMm;
            t.WidthMm = WidthMm;
            t.DirectionRad = DirectionRad;
            t.BorderWidthPix = BorderWidthPix;
            t.PositionMm = PositionMm;
            t.LengthDirectionRad = LengthDirectionRad;
            t.VelocityMmPs = VelocityMmPs;
            t.VelocityDirectionRad = VelocityDirectionRad;
            t.AngularVelocityRadPs = AngularVelocityRadPs;
            t.CircleTimes = CircleTimes;
            t.TimesCouter = TimesCouter;
            t.CircumcircleRadiusMm = CircumcircleRadiusMm;
            for (int i = 0; i < 4 && i < PolygonVertices.Count; i++)
            {
                t.PolygonVertices[i] = PolygonVertices[i];
            }
            return t;
        }
    }

    /// <summary>A ball (RadiusMm from the mission: balls may differ in size).</summary>
    [Serializable]
    public class Ball : RoundedDynamic, ICloneable
    {
#if URWPG_DRAWING
        public List<Point> TrajectoryPoints = new List<Point>();
#endif

        public Ball() { SetBall(); }
        public Ball(int radiusMm) { SetBall(); RadiusMm = radiusMm; }

#if URWPG_DRAWING
        public Ball(int radiusMm, Color color) { SetBall(); RadiusMm = radiusMm; ColorBorder = color; ColorFilled = color; }
#endif

        public void SetBall()
        {
            RadiusMm = 58;
#if URWPG_DRAWING
            ColorBorder = Color.Pink;
            ColorFilled = Color.Black;
#endif
            PositionMm = new xna.Vector3(0, 0, 0);
        }

        public override object Clone()
        {
            Ball t = new Ball();
            CopyMotionTo(t);
            return t;
        }
    }

    [Serializable]
    public class RoundedObstacle : RoundedStatic, ICloneable
    {
        public string Name;
        public bool IsDeletionAllowed;

        public RoundedObstacle() { }

#if URWPG_DRAWING
        public RoundedObstacle(string strName, xna.Vector3 positionMm, Color color, int radiusMm)
            : this(strName, positionMm, color, color, 0, radiusMm) { }

        public RoundedObstacle(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled, int radiusMm)
            : this(strName, positionMm, colorBorder, colorFilled, 0, radiusMm) { }

        public RoundedObstacle(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled,
                               int borderWithPix, int radiusMm)
        {
            Name = strName;
            PositionMm = positionMm;
            ColorBorder = colorBorder;
            ColorFilled = colorFilled;
            BorderWidthPix = borderWithPix;
            RadiusMm = radiusMm;
            IsDeletionAllowed = true;
        }
#endif

        public override object Clone()
        {
            RoundedObstacle t = new RoundedObstacle();
            t.Name = Name;
            CopyShapeTo(t);
            return t;
        }
    }

    [Serializable]
    public class RectangularObstacle : RectangularStatic, ICloneable
    {
        public string Name;
        public bool IsDeletionAllowed;

        public RectangularObstacle() { }

#if URWPG_DRAWING
        public RectangularObstacle(string strName, xna.Vector3 positionMm, Color color, int lengthMm, int widthMm,
                                   float directionDeg)
            : this(strName, positionMm, color, color, 0, lengthMm, widthMm, directionDeg) { }

        public RectangularObstacle(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled,
                                   int lengthMm, int widthMm, float directionDeg)
            : this(strName, positionMm, colorBorder, colorFilled, 0, lengthMm, widthMm, directionDeg) { }

        public RectangularObstacle(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled,
                                   int borderWithPix, int lengthMm, int widthMm, float directionDeg)
        {
            Name = strName;
            PositionMm = positionMm;
            ColorBorder = colorBorder;
            ColorFilled = colorFilled;
            BorderWidthPix = borderWithPix;
            LengthMm = lengthMm;
            WidthMm = widthMm;
            DirectionRad = xna.MathHelper.ToRadians(directionDeg);
            IsDeletionAllowed = true;
            CalculateCollisionDetectionParas();
        }
#endif

        public override object Clone()
        {
            RectangularObstacle t = new RectangularObstacle();
            t.Name = Name;
            CopyShapeTo(t);
            return t;
        }
    }

    [Serializable]
    public class Channel : RectangularStatic, ICloneable
    {
        public string Name;

        public Channel() { }

#if URWPG_DRAWING
        public Channel(string strName, xna.Vector3 positionMm, Color color, int lengthMm, int widthMm, float directionDeg)
            : this(strName, positionMm, color, color, 0, lengthMm, widthMm, directionDeg) { }

        public Channel(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled, int lengthMm,
                       int widthMm, float directionDeg)
            : this(strName, positionMm, colorBorder, colorFilled, 0, lengthMm, widthMm, directionDeg) { }

        public Channel(string strName, xna.Vector3 positionMm, Color colorBorder, Color colorFilled, int borderWithPix,
                       int lengthMm, int widthMm, float directionDeg)
        {
            Name = strName;
            PositionMm = positionMm;
            ColorBorder = colorBorder;
            ColorFilled = colorFilled;
            BorderWidthPix = borderWithPix;
            LengthMm = lengthMm;
            WidthMm = widthMm;
            DirectionRad = xna.MathHelper.ToRadians(directionDeg);
        }
#endif

        public override object Clone()
        {
            Channel t = new Channel();
            t.Name = Name;
            CopyShapeTo(t);
            return t;
        }
    }

    /// <summary>The server's mission singleton. In a strategy's process (as in its AppDomain in the original)
    /// nothing fills it: every member is null.</summary>
    public class MyMission
    {
        static MyMission instance;

        public static MyMission Instance()
        {
            lock (typeof(MyMission))
            {
                if (instance == null)
                {
                    instance = new MyMission();
                }
                return instance;
            }
        }

        MyMission() { }

        public Mission MissionRef;
        public MissionCommonPara ParasRef;
        public List<Team<RoboFish>> TeamsRef;
        public SimEnvironment EnvRef;
        public Decision[,] DecisionRef;
        public bool IsRomteMode = true;
    }

    /// <summary>Small helpers of the original's Common: extremes with their index, frame transformations.</summary>
    public static class UrwpgSimHelper
    {
        public static int Max(int value1, int value2, int value3, int value4, ref int seq)
        {
            int r = value1; seq = 0;
            if (value2 > r) { r = value2; seq = 1; }
            if (value3 > r) { r = value3; seq = 2; }
            if (value4 > r) { r = value4; seq = 3; }
            return r;
        }

        public static int Min(int value1, int value2, int value3, int value4, ref int seq)
        {
            int r = value1; seq = 0;
            if (value2 < r) { r = value2; seq = 1; }
            if (value3 < r) { r = value3; seq = 2; }
            if (value4 < r) { r = value4; seq = 3; }
            return r;
        }

        public static float Max(float value1, float value2, float value3, float value4, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4 }, true, ref seq);
        }

        public static float Min(float value1, float value2, float value3, float value4, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4 }, false, ref seq);
        }

        public static float Max(float value1, float value2, float value3, float value4, float value5, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4, value5 }, true, ref seq);
        }

        public static float Min(float value1, float value2, float value3, float value4, float value5, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4, value5 }, false, ref seq);
        }

        public static float Max(float value1, float value2, float value3, float value4, float value5, float value6,
                                float value7, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4, value5, value6, value7 }, true, ref seq);
        }

        public static float Min(float value1, float value2, float value3, float value4, float value5, float value6,
                                float value7, ref int seq)
        {
            return Extreme(new float[] { value1, value2, value3, value4, value5, value6, value7 }, false, ref seq);
        }

        // The first extreme wins ties (strict comparisons), seq is its index.
        static float Extreme(float[] v, bool max, ref int seq)
        {
            float r = v[0]; seq = 0;
            for (int i = 1; i < v.Length; i++)
            {
                if (max ? v[i] > r : v[i] < r) { r = v[i]; seq = i; }
            }
            return r;
        }

        /// <summary>Local to world: the local frame has its origin at (xLocalOri, zLocalOri) and its x axis at
        /// angle theta.</summary>
        public static void CoordinateTransformation(float theta, float xLocalOri, float zLocalOri, float xLocal,
                                                    float zLocal, ref float xWorld, ref float zWorld)
        {
            float c = (float)Math.Cos(theta);
            float s = (float)Math.Sin(theta);
            xWorld = xLocal * c - zLocal * s + xLocalOri;
            zWorld = xLocal * s + zLocal * c + zLocalOri;
        }

        public static void CoordinateTransformation(float theta, xna.Vector3 localOri, xna.Vector3 local, ref xna.Vector3 world)
        {
            CoordinateTransformation(theta, localOri.X, localOri.Z, local.X, local.Z, ref world.X, ref world.Z);
        }

        /// <summary>World to local (the inverse of the transformation above).</summary>
        public static void CoordinateTransformation(float theta, float xLocalOri, float zLocalOri, ref float xLocal,
                                                    ref float zLocal, float xWorld, float zWorld)
        {
            float c = (float)Math.Cos(theta);
            float s = (float)Math.Sin(theta);
            xLocal = xWorld * c + zWorld * s - xLocalOri * c - zLocalOri * s;
            zLocal = -xWorld * s + zWorld * c + xLocalOri * s - zLocalOri * c;
        }

        public static void CoordinateTransformation(float theta, xna.Vector3 localOri, ref xna.Vector3 local, xna.Vector3 world)
        {
            CoordinateTransformation(theta, localOri.X, localOri.Z, ref local.X, ref local.Z, world.X, world.Z);
        }
    }
}
