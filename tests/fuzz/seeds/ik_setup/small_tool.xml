<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <InverseKinematicsTool name="ik">
    <model_file>model.osim</model_file>
    <marker_file>trial.trc</marker_file>
    <time_range>0.5 1.5</time_range>
    <accuracy>1e-5</accuracy>
    <constraint_weight>Inf</constraint_weight>
    <IKTaskSet>
      <objects>
        <IKMarkerTask name="RHeel"><apply>true</apply><weight>10</weight></IKMarkerTask>
        <IKMarkerTask name="LHeel"><apply>false</apply><weight>1</weight></IKMarkerTask>
        <IKCoordinateTask name="knee_angle_r"><apply>true</apply><weight>0.5</weight>
          <value_type>manual_value</value_type><value>0.2</value></IKCoordinateTask>
      </objects>
    </IKTaskSet>
  </InverseKinematicsTool>
</OpenSimDocument>
