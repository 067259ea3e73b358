<?xml version="1.0" encoding="UTF-8"?>
<additional>
    <!-- python -m lavqa_sumo.scan - -study: a POI per studied conflict, coloured by its measure -->
    <poi id="minor_entry_right-150751448-149611526_1-40191606-0_1-153021549_1" type="lavqa_conflict rank 1" color="165,0,38" layer="10" x="2204.30" y="1043.10" width="6" height="6">
        <param key="conflict_id" value="minor_entry_right:150751448:149611526_1&gt;40191606#0_1:153021549_1" />
        <param key="rank" value="1" />
        <param key="kind" value="minor_entry_right" />
        <param key="junction_id" value="150751448" />
        <param key="loss_points" value="18.3" />
    </poi>
    <poi id="minor_entry_right-1560224383--142575704-0_1-143308542-14_1-143308542-13_1" type="lavqa_conflict rank 2" color="250,155,88" layer="10" x="1561.30" y="791.10" width="6" height="6">
        <param key="conflict_id" value="minor_entry_right:1560224383:-142575704#0_1&gt;143308542#14_1:143308542#13_1" />
        <param key="rank" value="2" />
        <param key="kind" value="minor_entry_right" />
        <param key="junction_id" value="1560224383" />
        <param key="loss_points" value="13.3" />
    </poi>
    <poi id="minor_entry_left-1560223464-137483015-5_1-142575704-15_1-142575704-14_1" type="lavqa_conflict rank 3" color="254,206,124" layer="10" x="2042.30" y="240.50" width="6" height="6">
        <param key="conflict_id" value="minor_entry_left:1560223464:137483015#5_1&gt;142575704#15_1:142575704#14_1" />
        <param key="rank" value="3" />
        <param key="kind" value="minor_entry_left" />
        <param key="junction_id" value="1560223464" />
        <param key="loss_points" value="11.7" />
    </poi>
    <poi id="minor_entry_left-1560224186--142575688-0_1-142575674-3_1-142575674-2_1" type="lavqa_conflict rank 4" color="255,241,168" layer="10" x="1488.20" y="665.60" width="6" height="6">
        <param key="conflict_id" value="minor_entry_left:1560224186:-142575688#0_1&gt;142575674#3_1:142575674#2_1" />
        <param key="rank" value="4" />
        <param key="kind" value="minor_entry_left" />
        <param key="junction_id" value="1560224186" />
        <param key="loss_points" value="10.0" />
    </poi>
    <poi id="left_turn-1560223382-190083608-0_2--172014854-2_1--190083608-1_2" type="lavqa_conflict rank 5" color="199,231,127" layer="10" x="1184.00" y="231.40" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223382:190083608#0_2&gt;-172014854#2_1:-190083608#1_2" />
        <param key="rank" value="5" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223382" />
        <param key="loss_points" value="6.7" />
    </poi>
    <poi id="left_turn-1560223254-318210371-1_2--142575704-18_1--318210371-2_2" type="lavqa_conflict rank 6" color="147,209,104" layer="10" x="2054.60" y="134.00" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223254:318210371#1_2&gt;-142575704#18_1:-318210371#2_2" />
        <param key="rank" value="6" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223254" />
        <param key="loss_points" value="5.0" />
    </poi>
    <poi id="left_turn-1560223962-314415495-5_1-38159999-0_1--314415495-6_1" type="lavqa_conflict rank 7" color="87,182,95" layer="10" x="2098.10" y="550.60" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223962:314415495#5_1&gt;38159999#0_1:-314415495#6_1" />
        <param key="rank" value="7" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223962" />
        <param key="loss_points" value="3.3" />
    </poi>
    <poi id="left_turn-1560224927--142575657-4_1--142575662-1_1-142575657-3_1" type="lavqa_conflict rank 8" color="23,147,78" layer="10" x="773.60" y="961.70" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224927:-142575657#4_1&gt;-142575662#1_1:142575657#3_1" />
        <param key="rank" value="8" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224927" />
        <param key="loss_points" value="1.7" />
    </poi>
    <poi id="left_turn-1560223462-38160000_1-38160001-0_1-172013798-3_1" type="lavqa_conflict rank 9" color="0,104,55" layer="10" x="1676.10" y="243.10" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223462:38160000_1&gt;38160001#0_1:172013798#3_1" />
        <param key="rank" value="9" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223462" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223615-142575658-0_0--143308562-6_1--142575658-1_1" type="lavqa_conflict rank 10" color="0,104,55" layer="10" x="854.00" y="397.30" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223615:142575658#0_0&gt;-143308562#6_1:-142575658#1_1" />
        <param key="rank" value="10" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223615" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223636--142575704-12_1-38159999-5_1-142575704-11_1" type="lavqa_conflict rank 11" color="0,104,55" layer="10" x="1904.70" y="393.90" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223636:-142575704#12_1&gt;38159999#5_1:142575704#11_1" />
        <param key="rank" value="11" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223636" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223649-314415495-1_1--142575709_1--314415495-2_1" type="lavqa_conflict rank 12" color="0,104,55" layer="10" x="2229.30" y="391.40" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223649:314415495#1_1&gt;-142575709_1:-314415495#2_1" />
        <param key="rank" value="12" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223649" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223728--142575694-2_1--143308505-3_1-142575694-1_1" type="lavqa_conflict rank 13" color="0,104,55" layer="10" x="1600.10" y="447.00" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223728:-142575694#2_1&gt;-143308505#3_1:142575694#1_1" />
        <param key="rank" value="13" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223728" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223979--142575688-4_1--142575691-1_1-142575688-3_1" type="lavqa_conflict rank 14" color="0,104,55" layer="10" x="1376.10" y="568.50" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223979:-142575688#4_1&gt;-142575691#1_1:142575688#3_1" />
        <param key="rank" value="14" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223979" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560223984--142575704-5_1-142575694-0_1-142575704-4_1" type="lavqa_conflict rank 15" color="0,104,55" layer="10" x="1751.70" y="570.40" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560223984:-142575704#5_1&gt;142575694#0_1:142575704#4_1" />
        <param key="rank" value="15" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560223984" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224022--142575656-11_1-142575674-0_1-142575656-10_1" type="lavqa_conflict rank 16" color="0,104,55" layer="10" x="1551.70" y="593.20" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224022:-142575656#11_1&gt;142575674#0_1:142575656#10_1" />
        <param key="rank" value="16" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224022" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224193-314415495-8_1--26991766-12_1--314415495-9_1" type="lavqa_conflict rank 17" color="0,104,55" layer="10" x="1995.20" y="663.50" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224193:314415495#8_1&gt;-26991766#12_1:-314415495#9_1" />
        <param key="rank" value="17" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224193" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224207--142575656-7_1--142575704-1_1-142575656-6_1" type="lavqa_conflict rank 18" color="0,104,55" layer="10" x="1650.50" y="676.30" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224207:-142575656#7_1&gt;-142575704#1_1:142575656#6_1" />
        <param key="rank" value="18" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224207" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224356-143308521-3_1-142575657-0_1--143308521-4_1" type="lavqa_conflict rank 19" color="0,104,55" layer="10" x="918.80" y="790.50" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224356:143308521#3_1&gt;142575657#0_1:-143308521#4_1" />
        <param key="rank" value="19" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224356" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224485-52081075-3_1-142575689_1--52081075-4_1" type="lavqa_conflict rank 20" color="0,104,55" layer="10" x="1345.30" y="836.80" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224485:52081075#3_1&gt;142575689_1:-52081075#4_1" />
        <param key="rank" value="20" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224485" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560224500-314415495-15_1-142575656-0_1--314415495-16_1" type="lavqa_conflict rank 21" color="0,104,55" layer="10" x="1822.70" y="836.20" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560224500:314415495#15_1&gt;142575656#0_1:-314415495#16_1" />
        <param key="rank" value="21" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560224500" />
        <param key="loss_points" value="0.0" />
    </poi>
    <poi id="left_turn-1560225233-142575684-4_1-142575662-0_1--142575684-5_1" type="lavqa_conflict rank 22" color="0,104,55" layer="10" x="905.20" y="1061.40" width="6" height="6">
        <param key="conflict_id" value="left_turn:1560225233:142575684#4_1&gt;142575662#0_1:-142575684#5_1" />
        <param key="rank" value="22" />
        <param key="kind" value="left_turn" />
        <param key="junction_id" value="1560225233" />
        <param key="loss_points" value="0.0" />
    </poi>
</additional>
