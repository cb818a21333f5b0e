MODULE Corner_Box
    ! Outside corner of a box, in world coordinates: a straight leg, a quarter
    ! circle round the corner welded as ArcC, then a small circular end crater.
    PERS tooldata tCorner:=[TRUE,[[0,0,300],[1,0,0,0]],[2,[0,0,100],[1,0,0,0],0,0,0]];
    CONST robtarget pPark:=[[1500,-100,700],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pLegStart:=[[1450,-150,450],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pLegEnd:=[[1450,-50,450],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pCornerMid:=[[1464.6447,-14.6447,450],[0,0,1,0],[0,0,0,0],
                                 [9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pCornerEnd:=[[1500,0,450],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pTrackEnd:=[[1600,0,450],[0,0,1,0],[0,0,0,0],[350,9E9,9E9,9E9,9E9,9E9]];
    CONST speeddata vApproach:=[150,200,5000,1000];
    PERS seamdata smCorner:=[0.2,0.4,[0,0,0,0,0,0,0,0,0],0,0,0,0,0,[0,0,0,0,0,0,0,0,0],
                             0,0,[0,0,0,0,0,0,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0];
    PERS welddata wdCorner:=[2,10,[20,0,-1,0,0,220,0,0,0],[0,0,0,0,0,0,0,0,0]];
    PERS weavedata wvNone:=[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0];
    PERS weavedata wvZig:=[1,0,3,4,0,0.2,0,0.2,0,0,0,0,0,0,0];

    PROC main()
        TPWrite "Corner box: ""outside"" weld";
        SetDO doGas, 0;
        MoveJ pPark, v2000, z100, tCorner;
        movel Offs(pLegStart, 0, 0, 60), vApproach, z10, tCorner;
        Weld_Corner;
        MoveL Offs(pCornerEnd, 0, 0, 80), v500\T:=2, fine, tCorner;
        MoveL pTrackEnd, v200, fine, tCorner;
        MoveC Offs(pTrackEnd, -20, 20, 50), Offs(pTrackEnd, -40, 0, 100), v200, z5, tCorner;
        MoveJ pPark, v2000, fine, tCorner;
    ENDPROC

    PROC Weld_Corner()
        SetDO doGas, 1;
        WaitTime 0.2;
        ArcCStart Offs(pLegStart, -10, 5, 0), pLegStart, vApproach, smCorner, wdCorner,
                  fine, tCorner;
        ArcL pLegEnd, v10, smCorner, wdCorner\Weave:=wvZig, z0, tCorner;
        ArcC pCornerMid, pCornerEnd, v10, smCorner, wdCorner\Weave:=wvZig, z0, tCorner;
        ArcLEnd Offs(pCornerEnd, 20, 0, 0), v10, smCorner, wdCorner\Weave:=wvNone, fine,
                tCorner;
        SetDO doGas, 0;
    ENDPROC
ENDMODULE
