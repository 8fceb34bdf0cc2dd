<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40600">
  <IKTaskSet>
    <objects>
      <IKMarkerTask name="R.Shoulder"><apply>true</apply><weight>5</weight></IKMarkerTask>
      <IKCoordinateTask name="pelvis_tilt"><apply>true</apply><weight>1</weight><value_type>default_value</value_type></IKCoordinateTask>
    </objects>
  </IKTaskSet>
</OpenSimDocument>
