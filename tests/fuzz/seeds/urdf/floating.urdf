<?xml version="1.0"?>
<robot name="free"><link name="world"/><link name="base"/>
<joint name="root" type="floating"><parent link="world"/><child link="base"/></joint></robot>
