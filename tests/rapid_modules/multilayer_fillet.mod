%%%
  VERSION:1
  LANGUAGE:ENGLISH
%%%
MODULE MultiLayer_Fillet
    ! Three-layer fillet on the jig: each layer up and to the side of the last.
    ! The torch is bent 30 degrees; the jig is turned 5 degrees on the table.
    PERS tooldata tTorch30:=[TRUE,[[0,-5,380],[0.965925826,0,-0.258819045,0]],
                             [3.1,[0,0,150],[1,0,0,0],0,0,0]];
    PERS wobjdata wJig:=[FALSE,TRUE,"",[[1250,-200,250],[0.999048222,0,0,0.043619387]],
                         [[0,0,0],[1,0,0,0]]];
    CONST jointtarget jHome:=[[0,-60,170,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST speeddata vRoot:=[6,30,200,15];
    CONST zonedata zApproach:=[FALSE,8,12,12,1.2,12,1.2];
    PERS seamdata smLayer:=[0.5,0.5,[0,0,0,0,0,0,0,0,0],0,0,0,0,0,[0,0,0,0,0,0,0,0,0],
                            0,0,[0,0,0,0,0,0,0,0,0],0,0,[0,0,0,0,0,0,0,0,0],0];
    PERS welddata wdLayer:=[4,0,[12,0,-1,0,0,280,0,0,0],[0,0,0,0,0,0,0,0,0]];
    PERS weavedata wvFill:=[3,0,5,6,0,0.3,0.3,0.3,0,0,0,0,0,0,0];
    CONST robtarget pSeamA:=[[40,60,10],[0,0.707106781,0.707106781,0],[0,0,0,1],
                             [9E9,9E9,9E9,9E9,9E9,9E9]];
    CONST robtarget pSeamB:=[[240,60,10],[0,0.707106781,0.707106781,0],[0,0,0,1],
                             [9E9,9E9,9E9,9E9,9E9,9E9]];
    VAR num nLayers:=3;

    PROC main()
        MoveAbsJ jHome\NoEOffs, v1000, z50, tool0;
        FOR layer FROM 1 TO nLayers DO
            WeldLayer 2.5 * (layer - 1), -1.5 * (layer - 1);
        ENDFOR
        MoveAbsJ jHome, v1000, fine, tool0;
    ENDPROC

    PROC WeldLayer(num dz, num dy)
        VAR robtarget pFrom;
        VAR robtarget pTo;
        pFrom := Offs(pSeamA, 0, dy, dz);
        pTo := Offs(pSeamB, 0, dy, dz);
        MoveJ RelTool(pFrom, 0, 0, -50), v800, zApproach, tTorch30\WObj:=wJig;
        WaitDI diClampClosed, 1\MaxTime:=5;
        ArcLStart pFrom, vRoot, smLayer, wdLayer, fine, tTorch30\WObj:=wJig;
        ArcLEnd pTo, vRoot, smLayer, wdLayer\Weave:=wvFill, fine, tTorch30\WObj:=wJig;
        MoveL RelTool(pTo, 0, 0, -40\Rx:=10\Rz:=-20), v300\V:=350, z20\Z:=15,
              tTorch30\WObj:=wJig;
        WaitTime \InPos, 0.5;
    ENDPROC
ENDMODULE
