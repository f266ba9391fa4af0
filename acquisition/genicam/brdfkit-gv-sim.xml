<?xml version="1.0" encoding="utf-8"?>
<!-- brdfkit's simulated GigE Vision camera, served by Aravis' fake GV camera (docs/camera.md,
     "The Aravis fake GigE Vision camera"). Features follow the GenICam SFNC; they map onto the
     registers Aravis' fake camera implements (arvfakecamera.h: image format, acquisition and
     trigger at 0x100-0x30c), plus brdfkit's own at 0x1000-0x100c, which the simulation fills:
     the sensor temperature, the black level and the filter wheel in front of the monochrome
     sensor. Units: ExposureTime in microseconds (the register holds whole microseconds, so a
     request is rounded), Gain in dB (register: hundredths of a dB), DeviceTemperature in degrees
     Celsius (register: hundredths), BlackLevel in 12-bit DN. -->
<RegisterDescription
	ModelName="GV-SIM-1"
	VendorName="brdfkit"
	StandardNameSpace="None"
	SchemaMajorVersion="1"
	SchemaMinorVersion="0"
	SchemaSubMinorVersion="1"
	MajorVersion="1"
	MinorVersion="0"
	SubMinorVersion="0"
	ToolTip="brdfkit simulated camera behind the Aravis fake GigE Vision camera"
	ProductGuid="0"
	VersionGuid="0"
	xmlns="http://www.genicam.org/GenApi/Version_1_0"
	xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
	xsi:schemaLocation="http://www.genicam.org/GenApi/Version_1_0 GenApiSchema.xsd">

	<Category Name="Root" NameSpace="Standard">
		<pFeature>DeviceControl</pFeature>
		<pFeature>ImageFormatControl</pFeature>
		<pFeature>AcquisitionControl</pFeature>
		<pFeature>AnalogControl</pFeature>
		<pFeature>TransportLayerControl</pFeature>
	</Category>

	<Category Name="DeviceControl" NameSpace="Standard">
		<pFeature>DeviceVendorName</pFeature>
		<pFeature>DeviceModelName</pFeature>
		<pFeature>DeviceVersion</pFeature>
		<pFeature>DeviceSerialNumber</pFeature>
		<pFeature>DeviceTemperature</pFeature>
		<pFeature>FilterSelect</pFeature>
	</Category>

	<StringReg Name="DeviceVendorName" NameSpace="Standard">
		<ToolTip>Manufacturer</ToolTip>
		<Address>0x48</Address>
		<Length>32</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>
	<StringReg Name="DeviceModelName" NameSpace="Standard">
		<ToolTip>Model</ToolTip>
		<Address>0x68</Address>
		<Length>32</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>
	<StringReg Name="DeviceVersion" NameSpace="Standard">
		<ToolTip>Device version</ToolTip>
		<Address>0x88</Address>
		<Length>32</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>
	<StringReg Name="DeviceSerialNumber" NameSpace="Standard">
		<ToolTip>Serial number</ToolTip>
		<Address>0xd8</Address>
		<Length>16</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<Float Name="DeviceTemperature" NameSpace="Standard">
		<ToolTip>Sensor temperature, degrees Celsius</ToolTip>
		<pValue>DeviceTemperatureConverter</pValue>
		<Unit>C</Unit>
	</Float>
	<Converter Name="DeviceTemperatureConverter" NameSpace="Custom">
		<FormulaTo>FROM * 100</FormulaTo>
		<FormulaFrom>TO / 100</FormulaFrom>
		<pValue>DeviceTemperatureRegister</pValue>
	</Converter>
	<IntReg Name="DeviceTemperatureRegister" NameSpace="Custom">
		<Address>0x1000</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Signed</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>

	<Enumeration Name="FilterSelect" NameSpace="Custom">
		<ToolTip>The filter in front of the monochrome sensor (brdfkit's filter wheel)</ToolTip>
		<EnumEntry Name="Clear" NameSpace="Custom"><Value>0</Value></EnumEntry>
		<EnumEntry Name="Red" NameSpace="Custom"><Value>1</Value></EnumEntry>
		<EnumEntry Name="Green" NameSpace="Custom"><Value>2</Value></EnumEntry>
		<EnumEntry Name="Blue" NameSpace="Custom"><Value>3</Value></EnumEntry>
		<pValue>FilterWheelRegister</pValue>
	</Enumeration>
	<IntReg Name="FilterWheelRegister" NameSpace="Custom">
		<Address>0x1008</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>

	<Category Name="ImageFormatControl" NameSpace="Standard">
		<pFeature>SensorWidth</pFeature>
		<pFeature>SensorHeight</pFeature>
		<pFeature>Width</pFeature>
		<pFeature>Height</pFeature>
		<pFeature>OffsetX</pFeature>
		<pFeature>OffsetY</pFeature>
		<pFeature>PixelFormat</pFeature>
	</Category>

	<Integer Name="SensorWidth" NameSpace="Standard"><pValue>SensorWidthRegister</pValue></Integer>
	<IntReg Name="SensorWidthRegister" NameSpace="Custom">
		<Address>0x11c</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Integer Name="SensorHeight" NameSpace="Standard"><pValue>SensorHeightRegister</pValue></Integer>
	<IntReg Name="SensorHeightRegister" NameSpace="Custom">
		<Address>0x118</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Integer Name="Width" NameSpace="Standard">
		<pValue>WidthRegister</pValue>
		<Min>8</Min>
		<pMax>WidthMax</pMax>
		<Inc>8</Inc>
	</Integer>
	<IntReg Name="WidthRegister" NameSpace="Custom">
		<Address>0x100</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Integer Name="Height" NameSpace="Standard">
		<pValue>HeightRegister</pValue>
		<Min>8</Min>
		<pMax>HeightMax</pMax>
		<Inc>8</Inc>
	</Integer>
	<IntReg Name="HeightRegister" NameSpace="Custom">
		<Address>0x104</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Integer Name="OffsetX" NameSpace="Standard">
		<pValue>OffsetXRegister</pValue>
		<Min>0</Min>
		<pMax>OffsetXMax</pMax>
		<Inc>4</Inc>
	</Integer>
	<IntReg Name="OffsetXRegister" NameSpace="Custom">
		<Address>0x130</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Integer Name="OffsetY" NameSpace="Standard">
		<pValue>OffsetYRegister</pValue>
		<Min>0</Min>
		<pMax>OffsetYMax</pMax>
		<Inc>4</Inc>
	</Integer>
	<IntReg Name="OffsetYRegister" NameSpace="Custom">
		<Address>0x134</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<IntSwissKnife Name="WidthMax" NameSpace="Standard">
		<pVariable Name="SW">SensorWidth</pVariable>
		<pVariable Name="OX">OffsetXRegister</pVariable>
		<Formula>SW - OX</Formula>
	</IntSwissKnife>
	<IntSwissKnife Name="HeightMax" NameSpace="Standard">
		<pVariable Name="SH">SensorHeight</pVariable>
		<pVariable Name="OY">OffsetYRegister</pVariable>
		<Formula>SH - OY</Formula>
	</IntSwissKnife>
	<IntSwissKnife Name="OffsetXMax" NameSpace="Custom">
		<pVariable Name="SW">SensorWidth</pVariable>
		<pVariable Name="W">WidthRegister</pVariable>
		<Formula>SW - W</Formula>
	</IntSwissKnife>
	<IntSwissKnife Name="OffsetYMax" NameSpace="Custom">
		<pVariable Name="SH">SensorHeight</pVariable>
		<pVariable Name="H">HeightRegister</pVariable>
		<Formula>SH - H</Formula>
	</IntSwissKnife>

	<Enumeration Name="PixelFormat" NameSpace="Standard">
		<EnumEntry Name="Mono8" NameSpace="Standard"><Value>17301505</Value></EnumEntry>
		<EnumEntry Name="Mono12" NameSpace="Standard"><Value>17825797</Value></EnumEntry>
		<EnumEntry Name="Mono16" NameSpace="Standard"><Value>17825799</Value></EnumEntry>
		<pValue>PixelFormatRegister</pValue>
	</Enumeration>
	<IntReg Name="PixelFormatRegister" NameSpace="Custom">
		<Address>0x128</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>

	<Category Name="AcquisitionControl" NameSpace="Standard">
		<pFeature>AcquisitionMode</pFeature>
		<pFeature>AcquisitionStart</pFeature>
		<pFeature>AcquisitionStop</pFeature>
		<pFeature>AcquisitionFrameRate</pFeature>
		<pFeature>TriggerSelector</pFeature>
		<pFeature>TriggerMode</pFeature>
		<pFeature>TriggerSource</pFeature>
		<pFeature>TriggerActivation</pFeature>
		<pFeature>TriggerSoftware</pFeature>
		<pFeature>ExposureTime</pFeature>
	</Category>

	<Command Name="AcquisitionStart" NameSpace="Standard">
		<pValue>AcquisitionCommandRegister</pValue>
		<CommandValue>1</CommandValue>
	</Command>
	<Command Name="AcquisitionStop" NameSpace="Standard">
		<pValue>AcquisitionCommandRegister</pValue>
		<CommandValue>0</CommandValue>
	</Command>
	<IntReg Name="AcquisitionCommandRegister" NameSpace="Custom">
		<Address>0x124</Address>
		<Length>4</Length>
		<AccessMode>WO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Enumeration Name="AcquisitionMode" NameSpace="Standard">
		<EnumEntry Name="Continuous" NameSpace="Standard"><Value>1</Value></EnumEntry>
		<EnumEntry Name="SingleFrame" NameSpace="Standard"><Value>2</Value></EnumEntry>
		<pValue>AcquisitionModeRegister</pValue>
	</Enumeration>
	<IntReg Name="AcquisitionModeRegister" NameSpace="Custom">
		<Address>0x12c</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Float Name="AcquisitionFrameRate" NameSpace="Standard">
		<pValue>AcquisitionFrameRateConverter</pValue>
		<Unit>Hz</Unit>
	</Float>
	<Converter Name="AcquisitionFrameRateConverter" NameSpace="Custom">
		<FormulaTo>(1000000 / FROM)</FormulaTo>
		<FormulaFrom>(1000000 / TO)</FormulaFrom>
		<pValue>AcquisitionFramePeriod</pValue>
	</Converter>
	<Integer Name="AcquisitionFramePeriod" NameSpace="Custom">
		<pValue>AcquisitionFramePeriodRegister</pValue>
		<Min>1000</Min>
		<Max>10000000</Max>
	</Integer>
	<IntReg Name="AcquisitionFramePeriodRegister" NameSpace="Custom">
		<Address>0x138</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Enumeration Name="TriggerSelector" NameSpace="Standard">
		<EnumEntry Name="FrameStart" NameSpace="Standard"><Value>0</Value></EnumEntry>
		<pValue>TriggerSelectorInteger</pValue>
	</Enumeration>
	<Integer Name="TriggerSelectorInteger" NameSpace="Custom"><Value>0</Value></Integer>
	<Enumeration Name="TriggerMode" NameSpace="Standard">
		<EnumEntry Name="Off" NameSpace="Standard"><Value>0</Value></EnumEntry>
		<EnumEntry Name="On" NameSpace="Standard"><Value>1</Value></EnumEntry>
		<pValue>TriggerModeRegister</pValue>
	</Enumeration>
	<IntReg Name="TriggerModeRegister" NameSpace="Custom">
		<Address>0x300</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Enumeration Name="TriggerSource" NameSpace="Standard">
		<EnumEntry Name="Line0" NameSpace="Standard"><Value>0</Value></EnumEntry>
		<EnumEntry Name="Software" NameSpace="Standard"><Value>1</Value></EnumEntry>
		<pValue>TriggerSourceRegister</pValue>
	</Enumeration>
	<IntReg Name="TriggerSourceRegister" NameSpace="Custom">
		<Address>0x304</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Enumeration Name="TriggerActivation" NameSpace="Standard">
		<EnumEntry Name="RisingEdge" NameSpace="Standard"><Value>0</Value></EnumEntry>
		<pValue>TriggerActivationRegister</pValue>
	</Enumeration>
	<IntReg Name="TriggerActivationRegister" NameSpace="Custom">
		<Address>0x308</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Command Name="TriggerSoftware" NameSpace="Standard">
		<pValue>TriggerSoftwareCommandRegister</pValue>
		<CommandValue>1</CommandValue>
	</Command>
	<IntReg Name="TriggerSoftwareCommandRegister" NameSpace="Custom">
		<Address>0x30c</Address>
		<Length>4</Length>
		<AccessMode>WO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Float Name="ExposureTime" NameSpace="Standard">
		<ToolTip>Exposure time in microseconds; the camera keeps whole microseconds</ToolTip>
		<pValue>ExposureTimeConverter</pValue>
		<Min>10.0</Min>
		<Max>60000000.0</Max>
		<Inc>1.0</Inc>
		<Unit>us</Unit>
	</Float>
	<Converter Name="ExposureTimeConverter" NameSpace="Custom">
		<FormulaTo>FROM</FormulaTo>
		<FormulaFrom>TO</FormulaFrom>
		<pValue>ExposureTimeRegister</pValue>
	</Converter>
	<IntReg Name="ExposureTimeRegister" NameSpace="Custom">
		<Address>0x120</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>

	<Category Name="AnalogControl" NameSpace="Standard">
		<pFeature>Gain</pFeature>
		<pFeature>BlackLevel</pFeature>
	</Category>
	<Float Name="Gain" NameSpace="Standard">
		<ToolTip>Analog gain in dB</ToolTip>
		<pValue>GainConverter</pValue>
		<Min>0.0</Min>
		<Max>24.0</Max>
		<Inc>0.01</Inc>
		<Unit>dB</Unit>
	</Float>
	<Converter Name="GainConverter" NameSpace="Custom">
		<FormulaTo>FROM * 100</FormulaTo>
		<FormulaFrom>TO / 100</FormulaFrom>
		<pValue>GainRawRegister</pValue>
	</Converter>
	<IntReg Name="GainRawRegister" NameSpace="Custom">
		<Address>0x110</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>
	<Float Name="BlackLevel" NameSpace="Standard">
		<ToolTip>Black level (offset) in 12-bit DN, fixed by the sensor</ToolTip>
		<pValue>BlackLevelConverter</pValue>
		<Unit>DN</Unit>
	</Float>
	<Converter Name="BlackLevelConverter" NameSpace="Custom">
		<FormulaTo>FROM * 100</FormulaTo>
		<FormulaFrom>TO / 100</FormulaFrom>
		<pValue>BlackLevelRegister</pValue>
	</Converter>
	<IntReg Name="BlackLevelRegister" NameSpace="Custom">
		<Address>0x1004</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>BigEndian</Endianess>
	</IntReg>

	<Category Name="TransportLayerControl" NameSpace="Standard">
		<pFeature>PayloadSize</pFeature>
	</Category>
	<IntSwissKnife Name="PayloadSize" NameSpace="Standard">
		<pVariable Name="WIDTH">Width</pVariable>
		<pVariable Name="HEIGHT">Height</pVariable>
		<pVariable Name="PIXELFORMAT">PixelFormat</pVariable>
		<Formula>WIDTH * HEIGHT * ((PIXELFORMAT&gt;&gt;16)&amp;0xFF) / 8</Formula>
	</IntSwissKnife>
	<Integer Name="TLParamsLocked" NameSpace="Standard">
		<Visibility>Invisible</Visibility>
		<Value>0</Value>
		<Min>0</Min>
		<Max>1</Max>
	</Integer>

	<Port Name="Device" NameSpace="Standard">
	</Port>
</RegisterDescription>
