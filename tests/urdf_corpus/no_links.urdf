<robot name="nolinks"/>
