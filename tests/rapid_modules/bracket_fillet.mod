MODULE Bracket_Fillet
    !***********************************************************
    ! Bracket fillet: one seam along the rib and round its end,
    ! weaving by length. Written for the RAPID importer's tests.
    ! The table is turned 10 degrees in the cell, the part on it 30.
    !***********************************************************
    PERS tooldata tWeldGun:=[TRUE,[[10,0,200],[0.991444861,0,0.130526192,0]],
                             [2.5,[0,0,120],[1,0,0,0],0,0,0]];
    TASK PERS wobjdata wobjTable:=[FALSE,TRUE,"",[[1300,-300,300],[0.996194698,0,0,0.087155743]],
                                   [[100,50,20],[0.965925826,0,0,0.258819045]]];
    PERS seamdata smFillet:=[0.5,0.5,[0,0,0,0,0,0,0,0,0],0,0,0,0,0,[0,0,0,0,0,0,0,0,0],
                             0,0,[0,0,0,0,0,0,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0];
    PERS welddata wdFillet:=[6,8,[38,0,-1,0,0,350,0,0,0],[0,0,0,0,0,0,0,0,0]];
    PERS weavedata wvFillet:=[1,0,4,3,0,0.3,0.2,0.3,10,-5,0,0.25,0,0,0];

    CONST robtarget pAbove:=[[50,0,250],[0,0,1,0],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    PERS robtarget pClamp:=[[50,100,250],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pStart:=[[100,200,5],[0,0,1,0],[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pRibEnd:=[[100,260,5],[0,0,1,0],[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pRound:=[[114.6447,295.3553,5],[0,0,1,0],[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pEnd:=[[150,310,5],[0,0,1,0],[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]];

    PROC main()
        MoveJ pAbove, v1000, z50, tWeldGun\WObj:=wobjTable;
        MoveL pClamp, v500, z10, tWeldGun\WObj:=wobjTable;
        MoveL Offs(pStart,0,0,30), v200, z5, tWeldGun\WObj:=wobjTable;
        Weld_Rib;
        MoveL Offs(pEnd,0,0,40), v100, fine, tWeldGun\WObj:=wobjTable;
        MoveJ pAbove, v1000, fine, tWeldGun\WObj:=wobjTable;
    ENDPROC

    PROC Weld_Rib()
        ! Gas on, strike at the start, along the rib, round the end
        SetDO doGas, high;
        WaitTime 0.3;
        ArcLStart pStart, v50, smFillet, wdFillet, fine, tWeldGun\WObj:=wobjTable;
        ArcL pRibEnd, v50, smFillet, wdFillet\Weave:=wvFillet, z1, tWeldGun\WObj:=wobjTable;
        ArcCEnd pRound, pEnd, v50, smFillet, wdFillet\Weave:=wvFillet, fine, tWeldGun
            \WObj:=wobjTable;
        SetDO doGas, low;
    ENDPROC
ENDMODULE
